"""Reading and writing single LiDAR frames: KITTI `.bin`, `.pcd` and `.ply` (Open3D tensor I/O), `.las` and
`.laz` (laspy)."""
from __future__ import annotations

import warnings
from pathlib import Path

import laspy
import numpy as np
import open3d as o3d

from datamodules.errors import DataError

FRAME_SUFFIXES = (".bin", ".pcd", ".ply", ".las", ".laz")
FAR = 10_000.0  # m: float32 points this far from the origin keep only millimetres to centimetres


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
    cloud = o3d.t.io.read_point_cloud(str(path), format=path.suffix.lower()[1:])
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


def read_las(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """`.las` / `.laz` (LAZ through laspy's lazrs backend): scaled x, y, z and the `intensity` field, which
    LAS stores as uint16: values above 255 are read as 16-bit (0-65535) and scaled to [0, 1], others as
    0-255. Points must lie in the sensor's frame, near the origin: a georeferenced file is refused."""
    try:
        las = laspy.read(path)
    except (laspy.errors.LaspyException, OSError, ValueError) as err:
        raise DataError(f"{path}: not a readable LAS/LAZ file ({err})") from None
    points = np.c_[las.x, las.y, las.z]
    if len(points) == 0:
        raise DataError(f"{path}: no points in this LAS file")
    reach = float(np.abs(points).max())
    if reach > FAR:
        raise DataError(f"{path}: points up to {reach:.0f} m from the origin (georeferenced?); frames must be in "
                        "the sensor's frame: subtract the sensor position before export")
    intensity = np.asarray(las.intensity, np.float32)
    if len(intensity) and intensity.max() > 255:
        intensity = intensity / 65535.0
    return points.astype(np.float32), intensity


def read_frame(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Read any supported frame file by its suffix (in any case)."""
    suffix = path.suffix.lower()
    if suffix == ".bin":
        return read_bin(path)
    if suffix in (".pcd", ".ply"):
        return read_cloud(path)
    if suffix in (".las", ".laz"):
        return read_las(path)
    raise DataError(f"{path}: unsupported frame type; use one of {', '.join(FRAME_SUFFIXES)}")
