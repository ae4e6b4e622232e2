"""Ground-truth correspondences: keypoints tracked over consecutive frames with known poses.

A keypoint p of the window's first frame t maps to the world point P = T_t p. In each later frame f of
the window, the scan point q nearest T_f^-1 P must lie within `radius`, and the match must be mutual:
the point of frame t nearest q (in the world) must be p itself. The observations must also agree with
each other: any two of a track lie within `radius` in the world (every pair of them is a positive, and
two later frames' points can otherwise be 2 x radius apart). A keypoint that fails in any frame is
dropped, so surfaces that moved (cars driving by) and ambiguous places drop out. Windows of `frames`
frames start every `stride` frames; `stride = frames` makes every frame belong to one window.

Wide baselines (`min_baseline` > 0): a window's frames are not consecutive but spread along the drive, each
the first frame whose sensor lies at least `min_baseline` from the previous one's; every positive pair then
sees its place from sensor positions at least `min_baseline` apart, the widest about
(`frames` - 1) x `min_baseline`. The checks are the same, so a track holds only surface points every frame
saw (occlusion and the changed view drop the rest). A list of baselines gives the windows of each (`[0, 4]`:
consecutive frames and frames 4 m apart), so training sees both short and wide baselines.

The gate trades label precision for tracks. Share of positive pairs whose noise-free surface points lie
within 0.2 m (simulated HDL-64E, seeds 2000-2001, 4 windows), and tracks per keypoint: gate 0.2 m without
the agreement check 95.4 % (66 %); with it: 0.2 m 98.0 % (59 %), 0.15 m 99.1 % (52 %), 0.1 m 99.5 % (38 %).
Evaluation labels must be right, training data plentiful: validation and test tracks use `eval_radius`
(0.1 m), training tracks `radius` (0.2 m). Trained on 0.1 m tracks, the 1.6 m `make train` model scored worse
on real scans (FPR95 4.99 % vs 4.12 % on the shared HDL-64E drive, 5.50 % vs 4.27 % on the HDL-32E pair):
fewer positives, and none with the sampling offsets that real keypoints have.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from itertools import combinations

import numpy as np
import open3d as o3d

from datamodules.errors import DataError
from datamodules.params import number_tuple
from datamodules.scans.scan import Scan


@dataclass(frozen=True)
class TrackParams:
    """Config key `data.tracks`."""

    frames: int = 5
    radius: float = 0.2
    stride: int = 5
    eval_radius: float = 0.1
    min_baseline: tuple[float, ...] = (0.0,)

    def __post_init__(self) -> None:
        if self.frames < 2:
            raise DataError(f"data.tracks.frames={self.frames}: a track needs at least 2 frames (paper: 5)")
        for key in ("radius", "eval_radius"):
            if not getattr(self, key) > 0:
                raise DataError(f"data.tracks.{key}={getattr(self, key)}: must be > 0 (m)")
        if self.stride < 1:
            raise DataError(f"data.tracks.stride={self.stride}: must be >= 1")
        value = self.min_baseline
        baselines = number_tuple((value,) if isinstance(value, (int, float)) else value)
        if not baselines or not all(b >= 0 for b in baselines):
            raise DataError(f"data.tracks.min_baseline={value}: give one or more distances >= 0 (m; 0 = "
                            "consecutive frames)")
        object.__setattr__(self, "min_baseline", baselines)

    def split(self, split: str) -> TrackParams:
        """The tracking of `split`: validation and test with the evaluation gate."""
        return self if split == "train" else replace(self, radius=self.eval_radius)

    def windows(self, poses: np.ndarray, name: str) -> list[list[int]]:
        """The frames of each tracking window of a sequence with sensor->world `poses` (N, 4, 4)."""
        length = len(poses)
        if length < self.frames:
            raise DataError(f"sequence {name}: {length} frames, but tracking needs at least "
                            f"data.tracks.frames={self.frames}; use a longer sequence or span")
        return [frames for baseline in self.min_baseline for frames in self._spaced(poses, baseline, name)]

    def _spaced(self, poses: np.ndarray, baseline: float, name: str) -> list[list[int]]:
        """The windows of frames at least `baseline` apart (0: consecutive frames)."""
        length = len(poses)
        if baseline == 0:
            starts = range(0, length - self.frames + 1, self.stride)
            return [list(range(start, start + self.frames)) for start in starts]
        position = poses[:, :3, 3]
        windows = []
        for start in range(0, length, self.stride):
            frames = [start]
            for f in range(start + 1, length):
                if len(frames) == self.frames:
                    break
                if np.linalg.norm(position[f] - position[frames[-1]]) >= baseline:
                    frames.append(f)
            if len(frames) == self.frames:
                windows.append(frames)
        if not windows:
            travel = np.linalg.norm(np.diff(position, axis=0), axis=1).sum()
            raise DataError(f"sequence {name}: its sensor travels {travel:.1f} m, too little for "
                            f"data.tracks.frames={self.frames} frames at least data.tracks.min_baseline="
                            f"{baseline:g} m apart; lower either or use a longer sequence")
        return windows


class NearestIndex:
    """Nearest-neighbour queries against one point set (Open3D's NearestNeighborSearch)."""

    def __init__(self, points: np.ndarray):
        self.nns = o3d.core.nns.NearestNeighborSearch(o3d.core.Tensor(np.ascontiguousarray(points, np.float64)))
        self.nns.knn_index()

    def query(self, queries: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Index of and distance to the nearest point for each query."""
        index, dist2 = self.nns.knn_search(o3d.core.Tensor(np.ascontiguousarray(queries, np.float64)), 1)
        return index.numpy()[:, 0].astype(np.int64), np.sqrt(dist2.numpy()[:, 0])


def track(scans: list[Scan], keypoints: np.ndarray, radius: float) -> np.ndarray:
    """(K', len(scans)) point indices of the keypoints (indices into scans[0]) that are tracked through
    every scan; column 0 holds the keypoints themselves."""
    world = [scan.world_points for scan in scans]
    first = NearestIndex(world[0])
    observed = [np.asarray(keypoints, np.int64)]
    alive = np.ones(len(keypoints), bool)
    target = world[0][keypoints]
    for points in world[1:]:
        match, dist = NearestIndex(points).query(target)
        back, _ = first.query(points[match])
        alive &= (dist <= radius) & (np.linalg.norm(world[0][back] - target, axis=1) <= radius)
        observed.append(match)
    matched = np.stack([points[o] for points, o in zip(world, observed)], axis=1)  # (K, frames, 3)
    for i, j in combinations(range(1, len(scans)), 2):
        alive &= np.linalg.norm(matched[:, i] - matched[:, j], axis=1) <= radius
    return np.stack(observed, axis=1)[alive]


def true_match(a: Scan, b: Scan, index_a: np.ndarray, index_b: np.ndarray, radius: float) -> np.ndarray:
    """For simulated scans: whether point `index_b` of `b` is a true correspondence of point `index_a` of
    `a` — on the same object, its exact surface point within `radius` of the other's."""
    same = a.object_ids[index_a] == b.object_ids[index_b]
    return same & (np.linalg.norm(a.surface[index_a] - b.surface[index_b], axis=1) <= radius)
