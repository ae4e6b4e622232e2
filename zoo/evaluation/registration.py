"""Whole-scan registration scored against true motions (the protocol of FCGF and later papers on KITTI):
scan pairs at least `min_distance` apart, the same uniformly sampled keypoints for every method, each pair
registered as `zoo.registration.pair.register` does; a pair is registered when RTE < `max_rte` and RRE <
`max_rre`."""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from datamodules.scans.scan import Scan
from zoo.descriptors.base import Descriptor
from zoo.registration.motion import RansacParams, motion_errors, within
from zoo.registration.pair import RegistrationParams, register


def distant_pairs(poses: np.ndarray, min_distance: float) -> list[tuple[int, int]]:
    """For each frame i, the first later frame j whose sensor lies at least `min_distance` from i's."""
    positions = poses[:, :3, 3]
    pairs = []
    for i in range(len(poses)):
        far = np.flatnonzero(np.linalg.norm(positions[i + 1:] - positions[i], axis=1) >= min_distance)
        if len(far):
            pairs.append((i, i + 1 + int(far[0])))
    return pairs


def turned(scan: Scan, yaw: float) -> Scan:
    """The scan turned by `yaw` (rad) about its sensor's z axis, as a sensor mounted at another heading
    would record it (its pose turned back, so its world points stay where they were)."""
    c, s = np.cos(yaw), np.sin(yaw)
    turn = np.eye(4)
    turn[:2, :2] = [[c, -s], [s, c]]
    points = (scan.points.astype(np.float64) @ turn[:3, :3].T).astype(scan.points.dtype)
    return replace(scan, points=points, pose=scan.pose @ np.linalg.inv(turn))


@dataclass(frozen=True)
class PairResult:
    """One scan pair registered by one descriptor: errors (m, deg), correspondences, those that the true
    motion brings within the RANSAC threshold of each other (`true_matches`), RANSAC inliers, seconds, and the
    quarter turn of b's patch frame that registered (`Registration.turn`)."""

    rte: float
    rre: float
    matches: int
    true_matches: int
    inliers: int
    seconds: float
    turn: int = 0

    def success(self, params: RegistrationParams) -> bool:
        return params.correct(self.rte, self.rre)


def register_pair(d: Descriptor, a: Scan, b: Scan, keys: tuple[np.ndarray, np.ndarray], truth: np.ndarray,
                  ransac_params: RansacParams, params: RegistrationParams) -> PairResult:
    """Register scan b (the source) onto scan a (true motion `truth`: b's sensor frame -> a's) with
    descriptor `d` at the keypoints `keys` of a and b."""
    r = register(d, a, b, keys, ransac_params, params)
    t_e, r_e = motion_errors(r.transform, truth)
    true = int(within(truth, r.source, r.target, ransac_params.threshold).sum())
    return PairResult(t_e, float(np.degrees(r_e)), len(r.matches), true, int(r.inliers.sum()), r.seconds, r.turn)
