"""FPFH (Rusu et al. 2009) through Open3D, at the keypoints only: 33 values."""
from __future__ import annotations

import numpy as np
import open3d as o3d

from zoo.handcrafted.neighbourhoods import normals, point_indices
from zoo.registry import HANDCRAFTED


@HANDCRAFTED.register("fpfh", size=33)
def fpfh(points: np.ndarray, keypoints: np.ndarray, radius: float, max_nn: int = 100) -> np.ndarray:
    """(K, 33) FPFH of `keypoints` (points of the scan `points`, sensor frame) within `radius`."""
    cloud = o3d.t.geometry.PointCloud(o3d.core.Tensor(np.ascontiguousarray(points, np.float64)))
    cloud.point.normals = o3d.core.Tensor(normals(points))
    # Open3D describes each distinct index once, so two keypoints on one scan point share a row
    unique, inverse = np.unique(point_indices(points, keypoints), return_inverse=True)
    feature = o3d.t.pipelines.registration.compute_fpfh_feature(cloud, max_nn=max_nn, radius=radius,
                                                                 indices=o3d.core.Tensor(unique))
    return feature.numpy().astype(np.float32)[inverse.ravel()]
