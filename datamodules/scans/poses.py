"""Pose files: KITTI 12-number rows, `calib.txt` transforms, and OXTS GPS/IMU records to poses."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from datamodules.errors import DataError

EARTH_RADIUS = 6378137.0  # metres, as in the KITTI devkit


def read_poses(path: Path, expected: int | None = None) -> np.ndarray:
    """Read KITTI pose rows (row-major 3x4 per line) into (N, 4, 4) float64.

    `expected` is the number of frames the poses must cover.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: poses file not found; give an existing file (data.poses=FILE) or none")
    try:
        rows = np.loadtxt(path, dtype=np.float64, ndmin=2)
    except ValueError as err:
        raise DataError(f"{path}: not a KITTI poses file (12 numbers per row): {err}") from None
    if rows.shape[1] != 12:
        raise DataError(f"{path}: rows have {rows.shape[1]} numbers, KITTI poses have 12 (a 3x4 matrix)")
    if expected is not None and len(rows) != expected:
        raise DataError(f"{path}: {len(rows)} poses for {expected} frames; "
                        "give one row per frame, in frame order")
    poses = np.tile(np.eye(4), (len(rows), 1, 1))
    poses[:, :3, :] = rows.reshape(-1, 3, 4)
    return poses


def write_poses(path: Path, poses: np.ndarray) -> None:
    """Write (N, 4, 4) poses as KITTI rows, atomically."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    np.savetxt(tmp, np.asarray(poses)[:, :3, :].reshape(-1, 12), fmt="%.12e")
    tmp.replace(path)


def read_matrix(path: Path) -> np.ndarray:
    """A rigid transform from a text file: a 4x4 matrix or one KITTI row (3x4), row-major."""
    path = Path(path)
    try:
        values = np.loadtxt(path, dtype=np.float64).reshape(-1)
    except (OSError, ValueError) as err:
        raise DataError(f"{path}: not a readable matrix file ({err})") from None
    if values.size not in (12, 16):
        raise DataError(f"{path}: {values.size} numbers; give a 4x4 matrix (16) or a 3x4 KITTI row (12)")
    matrix = np.eye(4)
    matrix[:3] = values[:12].reshape(3, 4)
    return matrix


def relative_to_first(poses: np.ndarray) -> np.ndarray:
    """Express every pose in the frame of the first one."""
    return np.linalg.inv(poses[0]) @ poses


def read_calib(path: Path) -> dict[str, np.ndarray]:
    """Parse a KITTI calibration file (`key: numbers` or `key numbers` per line) into arrays."""
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: calibration file not found; KITTI sequences need it for the "
                        "velodyne-to-camera transform")
    calib = {}
    for line in path.read_text().splitlines():
        parts = line.replace(":", " ", 1).split()
        if len(parts) > 1:
            try:
                calib[parts[0]] = np.array(parts[1:], dtype=np.float64)
            except ValueError:
                continue
    return calib


def calib_transform(calib: dict[str, np.ndarray], key: str, path: Path) -> np.ndarray:
    """A 3x4 entry of a calibration file as a 4x4 transform."""
    if key not in calib or calib[key].size != 12:
        raise DataError(f"{path}: no 12-number '{key}' entry")
    transform = np.eye(4)
    transform[:3, :] = calib[key].reshape(3, 4)
    return transform


def camera_to_sensor(poses_cam: np.ndarray, velo_to_cam: np.ndarray) -> np.ndarray:
    """KITTI odometry poses (camera frame) to sensor-frame poses: Tr^-1 . P . Tr."""
    return np.linalg.inv(velo_to_cam) @ poses_cam @ velo_to_cam


def sensor_to_camera(poses: np.ndarray, velo_to_cam: np.ndarray) -> np.ndarray:
    """Inverse of `camera_to_sensor`."""
    return velo_to_cam @ poses @ np.linalg.inv(velo_to_cam)


def oxts_to_poses(oxts: np.ndarray) -> np.ndarray:
    """IMU poses from OXTS rows (lat, lon, alt, roll, pitch, yaw, ...), as the KITTI devkit's
    `convertOxtsToPose`: Mercator projection scaled at the first latitude, R = Rz(yaw) Ry(pitch) Rx(roll),
    expressed in the first pose's frame."""
    lat, lon, alt, roll, pitch, yaw = (oxts[:, i] for i in range(6))
    scale = np.cos(np.deg2rad(lat[0]))
    tx = scale * EARTH_RADIUS * np.deg2rad(lon)
    ty = scale * EARTH_RADIUS * np.log(np.tan(np.deg2rad(90.0 + lat) / 2.0))
    c, s = np.cos, np.sin
    rx = _stack([[1, 0, 0], [0, c(roll), -s(roll)], [0, s(roll), c(roll)]], len(oxts))
    ry = _stack([[c(pitch), 0, s(pitch)], [0, 1, 0], [-s(pitch), 0, c(pitch)]], len(oxts))
    rz = _stack([[c(yaw), -s(yaw), 0], [s(yaw), c(yaw), 0], [0, 0, 1]], len(oxts))
    poses = np.tile(np.eye(4), (len(oxts), 1, 1))
    poses[:, :3, :3] = rz @ ry @ rx
    poses[:, :3, 3] = np.stack([tx, ty, alt], axis=1)
    return relative_to_first(poses)


def _stack(rows: list[list], n: int) -> np.ndarray:
    """(n, 3, 3) from a 3x3 nested list of scalars and length-n arrays."""
    return np.stack([np.stack([np.broadcast_to(np.asarray(v, np.float64), (n,)) for v in row], -1)
                     for row in rows], -2)
