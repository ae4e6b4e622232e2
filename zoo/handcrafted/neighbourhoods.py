"""Batched neighbourhoods and normals for the handcrafted descriptors (Open3D)."""
from __future__ import annotations

import numpy as np
import open3d as o3d


def radius_neighbours(points: np.ndarray, queries: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """All points within `radius` of each query, in one batched search: flat indices and (Q+1,) splits."""
    nns = o3d.core.nns.NearestNeighborSearch(o3d.core.Tensor(np.ascontiguousarray(points, np.float64)))
    nns.fixed_radius_index(radius)
    index, _, splits = nns.fixed_radius_search(o3d.core.Tensor(np.ascontiguousarray(queries, np.float64)), radius)
    return index.numpy().astype(np.int64), splits.numpy().astype(np.int64)


def normals(points: np.ndarray, radius: float = 0.5, max_nn: int = 30) -> np.ndarray:
    """Unit normals (N, 3) of a scan in its sensor frame, oriented towards the sensor at the origin.
    Open3D's legacy point cloud: its KD-tree hybrid search gives the same normals as the tensor
    `PointCloud.estimate_normals` about 45x faster on a 110k-point HDL-64E scan (0.6 s against 27 s)."""
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.ascontiguousarray(points, np.float64)))
    cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=radius, max_nn=max_nn))
    cloud.orient_normals_towards_camera_location(np.zeros(3))
    return np.array(cloud.normals)  # a copy: asarray would view memory freed with `cloud`


def point_indices(points: np.ndarray, keypoints: np.ndarray) -> np.ndarray:
    """Index of the scan point nearest each keypoint (keypoints are scan points)."""
    nns = o3d.core.nns.NearestNeighborSearch(o3d.core.Tensor(np.ascontiguousarray(points, np.float64)))
    nns.knn_index()
    index, _ = nns.knn_search(o3d.core.Tensor(np.ascontiguousarray(keypoints, np.float64)), 1)
    return index.numpy()[:, 0].astype(np.int64)
