"""Reading and writing single LiDAR frames: KITTI `.bin`, `.pcd` and `.ply` (Open3D tensor I/O)."""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import open3d as o3d

from datamodules.errors import DataError

FRAME_SUFFIXES = (".bin", ".pcd", ".ply")


def read_bin(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """KITTI velodyne file: float32 rows (x, y, z, intensity). Returns points (N,3), intensity (N,)."""
    size = path.stat().st_size
    if size == 0 or size % 16:
        raise DataError(f"{path}: {size} bytes is not a whole number of (x, y, z, intensity) float32 "
                        "records (16 bytes each); the file is truncated or not a KITTI .bin")
    data = np.fromfile(path, dtype=np.float32).reshape(-1, 4)
    return data[:, :3], data[:, 3]


def write_bin(path: Path, points: np.ndarray, intensity: np.ndarray) -> None:
    """Write a KITTI velodyne file."""
    np.hstack([points, intensity[:, None]]).astype(np.float32).tofile(path)


_warned_no_intensity: set[str] = set()


def read_cloud(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """`.pcd` / `.ply` through Open3D's tensor I/O; a missing `intensity` field reads as 0 (warned once)."""
    cloud = o3d.t.io.read_point_cloud(str(path))
    if "positions" not in cloud.point or len(cloud.point.positions) == 0:
        raise DataError(f"{path}: Open3D read no points; check that it is a valid point cloud file")
    points = cloud.point.positions.numpy().astype(np.float32)
    if "intensity" in cloud.point:
        intensity = cloud.point.intensity.numpy().reshape(-1).astype(np.float32)
    else:
        folder = str(path.parent)
        if folder not in _warned_no_intensity:
            _warned_no_intensity.add(folder)
            warnings.warn(f"{path}: no 'intensity' field; using 0 for frames in {folder}", stacklevel=2)
        intensity = np.zeros(len(points), np.float32)
    return points, intensity


def read_frame(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Read any supported frame file by its suffix."""
    if path.suffix == ".bin":
        return read_bin(path)
    if path.suffix in (".pcd", ".ply"):
        return read_cloud(path)
    raise DataError(f"{path}: unsupported frame type; use one of {', '.join(FRAME_SUFFIXES)}")
