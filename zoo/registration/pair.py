"""Two scans registered with a descriptor and nothing else: keypoints described on both, matches (mutual by
default), Open3D correspondence RANSAC, then point-to-plane ICP on the full scans. `python -m zoo.match`
runs it on a user's files; `zoo.evaluation.registration` scores it against true motions."""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import open3d as o3d

from datamodules.errors import DataError
from datamodules.scans.scan import Scan
from zoo.descriptors.base import Descriptor, Matches
from zoo.registration.motion import RansacParams, ransac


@dataclass(frozen=True)
class RegistrationParams:
    """Config key `registration`."""

    min_distance: float = 10.0   # sensor positions of an evaluated pair at least this far apart (m)
    mutual: bool = True          # keep a match only if each side is among the other's top_k best
    top_k: int = 1               # matches per source keypoint
    icp: bool = True             # refine with point-to-plane ICP on the full scans
    icp_voxel: float = 0.3       # ICP runs on the scans downsampled to this voxel (m)
    icp_distance: float = 1.0    # ICP correspondence distance (m); also the distance of the fitness
    max_rte: float = 2.0         # success: translation error below (m) ...
    max_rre: float = 5.0         # ... and rotation error below (deg)
    exact: bool | None = None    # match over all pairs (True), over candidates (False); None: the descriptor's way
    turns: int = 4               # a scene-frame model describes b at this many of the quarter turns 0, +1, -1, 2
                                 # (counter-clockwise) and keeps the one with the most RANSAC inliers (4: any
                                 # heading; 1: both scans' scene directions taken alike, as along one drive)

    def __post_init__(self) -> None:
        for key in ("min_distance", "icp_voxel", "icp_distance"):
            if not getattr(self, key) > 0:
                raise DataError(f"registration.{key}={getattr(self, key)}: must be > 0 (m)")
        if self.top_k < 1:
            raise DataError(f"registration.top_k={self.top_k}: must be >= 1")
        if self.turns not in (1, 2, 3, 4):
            raise DataError(f"registration.turns={self.turns}: must be 1, 2, 3 or 4 (quarter turns tried)")

    def correct(self, rte: float, rre: float) -> bool:
        """Whether a translation and a rotation error (m, deg) lie below `max_rte` and `max_rre`."""
        return bool(rte < self.max_rte and rre < self.max_rre)


@dataclass(frozen=True)
class Registration:
    """Scan b registered onto scan a. `transform` (4, 4) maps b's points into a's frame (NaN where RANSAC
    found no motion); `ransac_transform` is RANSAC's, before ICP. `matches` pair keypoints of b (`matches.a`
    into `keypoints_b`) with keypoints of a (`matches.b` into `keypoints_a`); `inliers` marks the matches
    within the RANSAC threshold after RANSAC's motion. `fitness` and `rmse`: the share of b's downsampled
    points within `icp_distance` of a's after `transform`, and their RMS distance (NaN without a motion).
    `timings`: seconds per stage. `turn`: the quarter turns (counter-clockwise, -1 to 2) of b's patch frame
    that registered (0 but for scene-frame models)."""

    transform: np.ndarray
    ransac_transform: np.ndarray
    keypoints_a: np.ndarray
    keypoints_b: np.ndarray
    matches: Matches
    inliers: np.ndarray
    fitness: float
    rmse: float
    timings: dict[str, float]
    turn: int = 0

    @property
    def source(self) -> np.ndarray:
        """(M, 3) matched keypoints of b, in b's frame."""
        return self.keypoints_b[self.matches.a]

    @property
    def target(self) -> np.ndarray:
        """(M, 3) the keypoints of a they were matched to, in a's frame."""
        return self.keypoints_a[self.matches.b]

    @property
    def seconds(self) -> float:
        return float(sum(self.timings.values()))


def _clouds(a: Scan, b: Scan, params: RegistrationParams, normals: bool) -> list[o3d.geometry.PointCloud]:
    """Both scans downsampled to `icp_voxel`, with normals if asked (point-to-plane ICP needs them)."""
    clouds = []
    for scan in (a, b):
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(scan.points.astype(np.float64)))
        cloud = cloud.voxel_down_sample(params.icp_voxel)
        if normals:
            cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(3 * params.icp_voxel, 30))
        clouds.append(cloud)
    return clouds


def refine(a: Scan, b: Scan, motion: np.ndarray, params: RegistrationParams, icp: bool = True
           ) -> tuple[np.ndarray, float, float]:
    """Point-to-plane ICP of scan b onto scan a from `motion` (b's frame -> a's), or with `icp` False the
    motion as it is: (motion, fitness, rmse) at `params.icp_distance`."""
    if not np.isfinite(motion).all():
        return motion, float("nan"), float("nan")
    target, source = _clouds(a, b, params, normals=icp)
    reg = o3d.pipelines.registration
    if icp:
        fit = reg.registration_icp(source, target, params.icp_distance, motion,
                                   reg.TransformationEstimationPointToPlane())
        motion = np.asarray(fit.transformation)
    else:
        fit = reg.evaluate_registration(source, target, params.icp_distance, motion)
    return motion, float(fit.fitness), float(fit.inlier_rmse)


TURN_ORDER = (0, 1, -1, 2)  # quarter turns of b's scene frame (counter-clockwise), nearest first

# zoo.match's RANSAC (conf/match.yaml): keypoints of two scans metres apart lie up to a sampling leaf apart
SCAN_RANSAC = RansacParams(threshold=0.6, edge_length=0.9, distance_check=True)


def register(d: Descriptor, a: Scan, b: Scan, keys: tuple[np.ndarray, np.ndarray] | None = None,
             ransac_params: RansacParams | None = None, params: RegistrationParams | None = None) -> Registration:
    """Register scan b (the source) onto scan a with descriptor `d`, at the keypoints `keys` of a and b
    (None: sampled as `d` samples them); `ransac_params` None: `SCAN_RANSAC`, as `zoo.match` uses. A scene-frame
    model tries `params.turns` quarter turns of b's frame (`Descriptor.describe_turns`)."""
    ransac_params, params = ransac_params or SCAN_RANSAC, params or RegistrationParams()
    turns = TURN_ORDER[:params.turns if d.patch is not None and d.patch.frame == "scene" else 1]
    timings = dict.fromkeys(("describe", "match", "ransac"), 0.0)
    start = time.perf_counter()
    fa = d.describe(a, None if keys is None else keys[0])
    fbs = d.describe_turns(b, None if keys is None else keys[1], turns)
    timings["describe"] = time.perf_counter() - start
    tries = []
    for fb in fbs:
        start = time.perf_counter()
        m = d.match(fb, fa, mutual=params.mutual, top_k=params.top_k, exact=params.exact)
        timings["match"] += time.perf_counter() - start
        start = time.perf_counter()
        tries.append((m, *ransac(fb.keypoints[m.a], fa.keypoints[m.b], ransac_params)))
        timings["ransac"] += time.perf_counter() - start
    best = max(range(len(turns)), key=lambda t: int(tries[t][2].sum()))
    m, coarse, inliers = tries[best]
    start = time.perf_counter()
    motion, fitness, rmse = refine(a, b, coarse, params, icp=params.icp)
    timings["icp" if params.icp else "fitness"] = time.perf_counter() - start
    return Registration(motion, coarse, fa.keypoints, fbs[best].keypoints, m, inliers, fitness, rmse, timings,
                        turns[best])
