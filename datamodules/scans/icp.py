"""Poses by chained scan-to-scan ICP (Open3D), for sources that come without poses.

Each frame is voxel-downsampled, normals are estimated, and frame t is registered to frame t-1 coarse to
fine, starting from the previous motion (constant velocity). `method` is `point_to_plane` (with a Tukey
robust kernel, so moving objects weigh little) or `gicp` (Open3D's generalized ICP).
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import open3d as o3d
from tqdm import tqdm

from datamodules.errors import DataError

reg = o3d.pipelines.registration


@dataclass(frozen=True)
class IcpParams:
    """Settings of the chained registration (config key `data.icp`)."""

    method: str = "point_to_plane"
    voxel: float = 0.2
    max_distances: tuple[float, ...] = (1.0, 0.4)
    iterations: int = 50

    def __post_init__(self) -> None:
        if self.method not in ("point_to_plane", "gicp"):
            raise DataError(f"data.icp.method={self.method!r}: use point_to_plane or gicp")
        if self.voxel <= 0 or not self.max_distances or min(self.max_distances) <= 0:
            raise DataError("data.icp.voxel and data.icp.max_distances must be positive")


def _prepare(points: np.ndarray, params: IcpParams) -> o3d.geometry.PointCloud:
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points.astype(np.float64)))
    cloud = cloud.voxel_down_sample(params.voxel)
    cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=3 * params.voxel, max_nn=30))
    return cloud


def register(source: o3d.geometry.PointCloud, target: o3d.geometry.PointCloud, init: np.ndarray,
             params: IcpParams) -> np.ndarray:
    """Transform taking `source` points into the `target` frame."""
    transform = init
    criteria = reg.ICPConvergenceCriteria(relative_fitness=1e-7, relative_rmse=1e-7,
                                          max_iteration=params.iterations)
    for distance in params.max_distances:
        if params.method == "gicp":
            estimation = reg.TransformationEstimationForGeneralizedICP()
            result = reg.registration_generalized_icp(source, target, distance, transform, estimation, criteria)
        else:
            estimation = reg.TransformationEstimationPointToPlane(reg.TukeyLoss(k=distance / 2))
            result = reg.registration_icp(source, target, distance, transform, estimation, criteria)
        transform = result.transformation
    return transform


def chain_poses(load_points: Callable[[int], np.ndarray], count: int, params: IcpParams,
                desc: str = "ICP poses") -> np.ndarray:
    """(count, 4, 4) poses of each frame in the first frame's frame, by chained scan-to-scan ICP."""
    poses = np.tile(np.eye(4), (count, 1, 1))
    motion = np.eye(4)
    previous = _prepare(load_points(0), params)
    for i in tqdm(range(1, count), desc=desc, unit="frame"):
        current = _prepare(load_points(i), params)
        motion = register(current, previous, motion, params)
        poses[i] = poses[i - 1] @ motion
        previous = current
    return poses


def motion_errors(estimated: Sequence[np.ndarray], exact: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Per consecutive-frame motion: translation error (m) and rotation error (deg) of `estimated`."""
    est, ref = np.asarray(estimated), np.asarray(exact)
    d_est = np.linalg.inv(est[:-1]) @ est[1:]
    d_ref = np.linalg.inv(ref[:-1]) @ ref[1:]
    delta = np.linalg.inv(d_ref) @ d_est
    trans = np.linalg.norm(delta[:, :3, 3], axis=1)
    cos = np.clip((np.trace(delta[:, :3, :3], axis1=1, axis2=2) - 1) / 2, -1.0, 1.0)
    return trans, np.rad2deg(np.arccos(cos))


def neighbour_share(points: np.ndarray, reference: np.ndarray, radius: float) -> float:
    """Share of `points` with a point of `reference` within `radius` (both in one frame)."""
    nns = o3d.core.nns.NearestNeighborSearch(o3d.core.Tensor(np.ascontiguousarray(reference, np.float64)))
    nns.knn_index()
    _, dist2 = nns.knn_search(o3d.core.Tensor(np.ascontiguousarray(points, np.float64)), 1)
    return float((dist2.numpy()[:, 0] <= radius * radius).mean())
