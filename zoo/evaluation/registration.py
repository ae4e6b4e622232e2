"""Whole-scan registration from descriptor matches (the protocol of FCGF and later papers on KITTI):
scan pairs at least `min_distance` apart, the same uniformly sampled keypoints for every method, the
`top_k` best matches of each source keypoint (kept only where mutual if `mutual`), Open3D correspondence
RANSAC, optional point-to-plane ICP on the full scans; a pair is registered when RTE < `max_rte` and RRE < `max_rre`."""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import open3d as o3d

from datamodules.errors import DataError
from datamodules.scans.scan import Scan
from zoo.descriptors.base import Descriptor
from zoo.evaluation.alignment import RansacParams, motion_errors, ransac, within


@dataclass(frozen=True)
class RegistrationParams:
    """Config key `registration`."""

    min_distance: float = 10.0   # sensor positions of a pair at least this far apart (m)
    mutual: bool = True          # keep a match only if each side is among the other's top_k best
    top_k: int = 1               # matches per source keypoint
    icp: bool = True             # refine with point-to-plane ICP on the full scans
    icp_voxel: float = 0.3       # ICP runs on the scans downsampled to this voxel (m)
    icp_distance: float = 1.0    # ICP correspondence distance (m)
    max_rte: float = 2.0         # success: translation error below (m) ...
    max_rre: float = 5.0         # ... and rotation error below (deg)

    def __post_init__(self) -> None:
        for key in ("min_distance", "icp_voxel", "icp_distance"):
            if not getattr(self, key) > 0:
                raise DataError(f"registration.{key}={getattr(self, key)}: must be > 0 (m)")
        if self.top_k < 1:
            raise DataError(f"registration.top_k={self.top_k}: must be >= 1")


def distant_pairs(poses: np.ndarray, min_distance: float) -> list[tuple[int, int]]:
    """For each frame i, the first later frame j whose sensor lies at least `min_distance` from i's."""
    positions = poses[:, :3, 3]
    pairs = []
    for i in range(len(poses)):
        far = np.flatnonzero(np.linalg.norm(positions[i + 1:] - positions[i], axis=1) >= min_distance)
        if len(far):
            pairs.append((i, i + 1 + int(far[0])))
    return pairs


def refine(a: Scan, b: Scan, motion: np.ndarray, params: RegistrationParams) -> np.ndarray:
    """Point-to-plane ICP of scan b onto scan a from `motion` (b's sensor frame -> a's)."""
    clouds = []
    for scan in (a, b):
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(scan.points.astype(np.float64)))
        cloud = cloud.voxel_down_sample(params.icp_voxel)
        cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(3 * params.icp_voxel, 30))
        clouds.append(cloud)
    reg = o3d.pipelines.registration
    fit = reg.registration_icp(clouds[1], clouds[0], params.icp_distance, motion,
                               reg.TransformationEstimationPointToPlane())
    return np.asarray(fit.transformation)


@dataclass(frozen=True)
class PairResult:
    """One scan pair registered by one descriptor: errors (m, deg), correspondences, those that the true
    motion brings within the RANSAC threshold of each other (`true_matches`), RANSAC inliers, seconds."""

    rte: float
    rre: float
    matches: int
    true_matches: int
    inliers: int
    seconds: float

    def success(self, params: RegistrationParams) -> bool:
        return bool(self.rte < params.max_rte and self.rre < params.max_rre)


def register_pair(d: Descriptor, a: Scan, b: Scan, keys: tuple[np.ndarray, np.ndarray], truth: np.ndarray,
                  ransac_params: RansacParams, params: RegistrationParams) -> PairResult:
    """Register scan b (the source) onto scan a (true motion `truth`: b's sensor frame -> a's) with
    descriptor `d` at the keypoints `keys` of a and b."""
    start = time.perf_counter()
    fa, fb = d.describe(a, keys[0]), d.describe(b, keys[1])
    m = d.match(fb, fa, mutual=params.mutual, top_k=params.top_k)
    src, dst = fb.keypoints[m.a], fa.keypoints[m.b]
    motion, inliers = ransac(src, dst, ransac_params)
    if params.icp and np.isfinite(motion).all():
        motion = refine(a, b, motion, params)
    seconds = time.perf_counter() - start
    t_e, r_e = motion_errors(motion, truth)
    true = int(within(truth, src, dst, ransac_params.threshold).sum())
    return PairResult(t_e, float(np.degrees(r_e)), len(m), true, int(inliers.sum()), seconds)
