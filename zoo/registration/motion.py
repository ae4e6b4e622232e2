"""Rigid motion from point correspondences, and its error against the ground truth (the paper's t_e, r_e).

`kabsch` is the least-squares motion of all correspondences (Kabsch / Umeyama without scale);
`ransac` filters them with Open3D's correspondence RANSAC (optionally pruning samples with Open3D's
edge-length and distance checkers, as its global registration does) and fits the least-squares motion
of the inliers (Open3D's own estimate rests on three correspondences only). A motion that cannot be
estimated (fewer than three correspondences, or RANSAC finding no consensus) is a (4, 4) matrix of NaN,
so its errors are NaN too.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d

from datamodules.errors import DataError

FAILED = np.full((4, 4), np.nan)


@dataclass(frozen=True)
class RansacParams:
    """Config key `ransac`: inlier `threshold` (m), Open3D's convergence criteria, and its checkers:
    `edge_length` (a sample is kept when each edge between its points is at least this share of the
    matching edge on the other side; None: off) and `distance_check` (all sample points within `threshold`
    after the sample's motion)."""

    threshold: float = 0.3
    iterations: int = 100000
    confidence: float = 0.999
    seed: int = 0
    edge_length: float | None = None
    distance_check: bool = False

    def __post_init__(self) -> None:
        if not self.threshold > 0:
            raise DataError(f"ransac.threshold={self.threshold}: the inlier distance must be > 0 (m)")
        if self.iterations < 1 or not 0 < self.confidence < 1:
            raise DataError(f"ransac: iterations={self.iterations}, confidence={self.confidence}; "
                            "need iterations >= 1 and 0 < confidence < 1")
        if self.edge_length is not None and not 0 < self.edge_length < 1:
            raise DataError(f"ransac.edge_length={self.edge_length}: the edge-length similarity must lie in (0, 1) "
                            "(Open3D's default 0.9), or null for no check")

    def describe(self) -> str:
        """The settings in words, for reports."""
        checks = ([f", edge-length check {self.edge_length}"] if self.edge_length else []) + (
            [", distance check"] if self.distance_check else [])
        return (f"inlier threshold {self.threshold} m, at most {self.iterations} iterations, confidence "
                f"{self.confidence}" + "".join(checks))

    def checkers(self) -> list:
        """Open3D's correspondence checkers these settings ask for."""
        reg = o3d.pipelines.registration
        return ([reg.CorrespondenceCheckerBasedOnEdgeLength(self.edge_length)] if self.edge_length else []) + (
            [reg.CorrespondenceCheckerBasedOnDistance(self.threshold)] if self.distance_check else [])


def kabsch(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """(4, 4) rigid motion T minimising sum |T src_i - dst_i|^2 over (K, 3) rows; NaN for K < 3."""
    if len(src) < 3:
        return FAILED.copy()
    src, dst = np.asarray(src, np.float64), np.asarray(dst, np.float64)
    ca, cb = src.mean(0), dst.mean(0)
    u, _, vt = np.linalg.svd((src - ca).T @ (dst - cb))
    flip = np.diag([1.0, 1.0, np.sign(np.linalg.det(vt.T @ u.T))])  # a rotation, never a reflection
    motion = np.eye(4)
    motion[:3, :3] = vt.T @ flip @ u.T
    motion[:3, 3] = cb - motion[:3, :3] @ ca
    return motion


def transform(motion: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(K, 3) points moved by a (4, 4) motion."""
    return np.asarray(points, np.float64) @ motion[:3, :3].T + motion[:3, 3]


def within(motion: np.ndarray, src: np.ndarray, dst: np.ndarray, threshold: float) -> np.ndarray:
    """(K,) mask of the rows `src[i] <-> dst[i]` that `motion` brings within `threshold` of each other."""
    return np.linalg.norm(transform(motion, src) - dst, axis=1) < threshold


def ransac(src: np.ndarray, dst: np.ndarray, params: RansacParams) -> tuple[np.ndarray, np.ndarray]:
    """Open3D correspondence RANSAC over rows `src[i] <-> dst[i]`: the least-squares (4, 4) motion of its
    inliers (NaN on failure) and the (K,) inlier mask (within `params.threshold` after RANSAC's motion)."""
    if len(src) < 3:
        return FAILED.copy(), np.zeros(len(src), bool)
    reg = o3d.pipelines.registration
    clouds = [o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(p, np.float64))) for p in (src, dst)]
    pairs = o3d.utility.Vector2iVector(np.repeat(np.arange(len(src), dtype=np.int32)[:, None], 2, 1))
    o3d.utility.random.seed(params.seed)
    fit = reg.registration_ransac_based_on_correspondence(
        *clouds, pairs, params.threshold, reg.TransformationEstimationPointToPoint(False), 3, params.checkers(),
        reg.RANSACConvergenceCriteria(params.iterations, params.confidence))
    if len(fit.correspondence_set) < 3:
        return FAILED.copy(), np.zeros(len(src), bool)
    inliers = within(np.asarray(fit.transformation), src, dst, params.threshold)
    return kabsch(src[inliers], dst[inliers]), inliers


def motion_errors(estimate: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    """(t_e, r_e): translation error norm (m) and rotation angle of R_estimate^T R_truth (rad)."""
    t_e = float(np.linalg.norm(estimate[:3, 3] - truth[:3, 3]))
    cos = (np.trace(estimate[:3, :3].T @ truth[:3, :3]) - 1.0) / 2.0
    return t_e, float(np.arccos(np.clip(cos, -1.0, 1.0)))
