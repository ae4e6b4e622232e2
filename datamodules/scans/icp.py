"""Poses by chained scan-to-scan ICP (Open3D), for sources that come without poses.

Each frame is voxel-downsampled, normals are estimated, and frame t is registered to frame t-1 coarse to
fine, starting from the previous motion (constant velocity). `method` is `point_to_plane` (with a Tukey
robust kernel, so moving objects weigh little) or `gicp` (Open3D's generalized ICP).

Chained motions drift: the error of frame t+k relative to frame t grows with k, and a tracking window
spans 4 motions. With `window` > 1, frame t is also registered to frames t-2 .. t-window (starting from
the chained estimate), and the poses are optimised jointly over all these edges in Open3D pose graphs of
`block` frames (dense solver: blocks keep it small), each block starting at the refined last pose of
the one before. Edges beyond t-1 are loop closures that the optimiser may prune where they disagree.
This costs `window` registrations per frame instead of one (measured in `zoo.bench suites=[icp]`).
"""
from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import open3d as o3d
from tqdm import tqdm

from datamodules.errors import DataError

reg = o3d.pipelines.registration


@dataclass(frozen=True)
class IcpParams:
    """Settings of the chained registration (config key `data.source.icp`)."""

    method: str = "point_to_plane"
    voxel: float = 0.2
    max_distances: tuple[float, ...] = (1.0, 0.4)
    iterations: int = 50
    window: int = 4
    block: int = 50

    def __post_init__(self) -> None:
        if self.method not in ("point_to_plane", "gicp"):
            raise DataError(f"data.source.icp.method={self.method!r}: use point_to_plane or gicp")
        if self.voxel <= 0 or not self.max_distances or min(self.max_distances) <= 0:
            raise DataError("data.source.icp.voxel and data.source.icp.max_distances must be positive")
        if self.window < 1 or self.block < 2:
            raise DataError(f"data.source.icp.window={self.window}, block={self.block}: window must be >= 1 "
                            "(1 = chained only), block >= 2")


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
    """(count, 4, 4) poses of each frame in the first frame's frame: chained scan-to-scan ICP, refined
    over `params.window` frames (module docstring). Holds `window` prepared frames at a time."""
    poses = np.tile(np.eye(4), (count, 1, 1))
    motion = np.eye(4)
    recent: deque[tuple[int, o3d.geometry.PointCloud]] = deque(maxlen=params.window)
    edges = []  # (source, target, transform source -> target, information)
    for i in tqdm(range(count), desc=desc, unit="frame"):
        current = _prepare(load_points(i), params)
        for j, cloud in reversed(recent):  # i-1 first: it sets the chained pose the others start from
            init = motion if j == i - 1 else np.linalg.inv(poses[j]) @ poses[i]
            transform = register(current, cloud, init, params)
            if j == i - 1:
                motion, poses[i] = transform, poses[j] @ transform
            if params.window > 1:
                info = reg.get_information_matrix_from_point_clouds(current, cloud, params.max_distances[-1],
                                                                    transform)
                edges.append((i, j, transform, info))
        recent.append((i, current))
    return refine_poses(poses, edges, params) if params.window > 1 else poses


def refine_poses(poses: np.ndarray, edges: list, params: IcpParams) -> np.ndarray:
    """`poses` optimised over the registration `edges`, block by block (Open3D pose graphs). Each block
    starts `window` - 1 frames into the one before, so every edge lies in a block; its first frame,
    refined already, is held fixed."""
    out = poses.copy()
    option = reg.GlobalOptimizationOption(max_correspondence_distance=params.max_distances[-1],
                                          edge_prune_threshold=0.25, reference_node=0)
    for start in range(0, len(poses) - 1, params.block):
        first, stop = max(0, start - params.window + 1), min(len(poses), start + params.block + 1)
        graph = reg.PoseGraph()
        base = out[start] @ np.linalg.inv(poses[start])  # frames past `start` continue from its refined pose
        for k in range(first, stop):
            graph.nodes.append(reg.PoseGraphNode(out[k] if k <= start else base @ poses[k]))
        for i, j, transform, info in edges:
            if first <= j < i < stop:
                graph.edges.append(reg.PoseGraphEdge(i - first, j - first, transform, info, uncertain=i - j > 1))
        with o3d.utility.VerbosityContextManager(o3d.utility.VerbosityLevel.Error):
            reg.global_optimization(graph, reg.GlobalOptimizationLevenbergMarquardt(),
                                    reg.GlobalOptimizationConvergenceCriteria(), option)
        out[first + 1:stop] = np.stack([np.asarray(node.pose) for node in graph.nodes])[1:]
    return out


def motion_errors(estimated: Sequence[np.ndarray], exact: Sequence[np.ndarray], gap: int = 1
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Per motion from frame t to t+gap: translation error (m) and rotation error (deg) of `estimated`."""
    est, ref = np.asarray(estimated), np.asarray(exact)
    d_est = np.linalg.inv(est[:-gap]) @ est[gap:]
    d_ref = np.linalg.inv(ref[:-gap]) @ ref[gap:]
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
