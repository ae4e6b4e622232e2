"""KITTI sources: odometry layout (camera-frame poses + `calib.txt` Tr) and tracking layout (OXTS poses).

Odometry: `ROOT/sequences/XX/velodyne/*.bin`, `ROOT/sequences/XX/calib.txt`, poses in `ROOT/poses/XX.txt`
(or `ROOT/sequences/XX/poses.txt`, as SemanticKITTI ships them).
Tracking: `ROOT/[training/]velodyne/XXXX/*.bin`, `.../oxts/XXXX.txt`, `.../calib/XXXX.txt` (`Tr_imu_velo`).
Poses are returned in the sensor frame, relative to the first frame.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from datamodules.errors import DataError
from datamodules.scans.files import frame_files
from datamodules.scans.io import read_bin, write_bin
from datamodules.scans.poses import (calib_transform, camera_to_sensor, oxts_to_poses, read_calib, read_poses,
                                     relative_to_first, sensor_to_camera, write_poses)
from datamodules.scans.scan import Scan, make_scan
from datamodules.scans.sequence import ScanSequence
from datamodules.scans.sweep import deskew


class KittiSequence(ScanSequence):
    """One KITTI sequence; `layout` is `odometry`, `tracking` or `auto` (detected from the folders)."""

    def __init__(self, root: str | Path, sequence: str | int, layout: str = "auto", sensor: str = "hdl64e",
                 deskew: bool = False):
        """`deskew`: de-skew every frame with its motion to the next (`datamodules.scans.sweep`)."""
        self.root, self.deskew = Path(root), deskew
        if not self.root.is_dir():
            raise DataError(f"{self.root}: no such directory (data.root); point it at a KITTI dataset")
        self.layout = _detect_layout(self.root) if layout == "auto" else layout
        self.sensor = sensor
        if self.layout == "odometry":
            self.name = f"{int(sequence):02d}"
            self.files, self._poses = _odometry(self.root, self.name)
        elif self.layout == "tracking":
            self.name = f"{int(sequence):04d}"
            self.files, self._poses = _tracking(_tracking_root(self.root), self.name)
        else:
            raise DataError(f"data.layout={layout!r}: use odometry, tracking or auto")

    @property
    def poses(self) -> np.ndarray:
        return self._poses

    def __len__(self) -> int:
        return len(self.files)

    def __getitem__(self, index: int) -> Scan:
        index = self._check_index(index)
        points, intensity = read_bin(self.files[index])
        if self.deskew:
            points = deskew(points, self.sweep_motion(index))
        return make_scan(points, intensity, self._poses[index], self.sensor, str(self.files[index]))


def _detect_layout(root: Path) -> str:
    if (root / "sequences").is_dir():
        return "odometry"
    if (_tracking_root(root) / "oxts").is_dir():
        return "tracking"
    raise DataError(f"{root}: neither KITTI odometry (sequences/) nor tracking (oxts/, velodyne/) layout; "
                    "check data.root")


def _tracking_root(root: Path) -> Path:
    return root / "training" if (root / "training").is_dir() else root


def _odometry(root: Path, name: str) -> tuple[list[Path], np.ndarray]:
    seq = root / "sequences" / name
    files = frame_files(seq / "velodyne", key="data.sequences", suffixes=(".bin",))
    velo_to_cam = calib_transform(read_calib(seq / "calib.txt"), "Tr", seq / "calib.txt")
    pose_file = next((p for p in (root / "poses" / f"{name}.txt", seq / "poses.txt") if p.is_file()), None)
    if pose_file is None:
        raise DataError(f"{root}: no poses for sequence {name} (looked for poses/{name}.txt and "
                        f"sequences/{name}/poses.txt); use data=folder to estimate them by ICP")
    poses = camera_to_sensor(read_poses(pose_file, expected=len(files)), velo_to_cam)
    return files, relative_to_first(poses)


def _tracking(root: Path, name: str) -> tuple[list[Path], np.ndarray]:
    files = frame_files(root / "velodyne" / name, key="data.sequences", suffixes=(".bin",))
    oxts_file = root / "oxts" / f"{name}.txt"
    if not oxts_file.is_file():
        raise DataError(f"{oxts_file}: OXTS file not found for tracking sequence {name}")
    oxts = np.loadtxt(oxts_file, ndmin=2)
    if len(oxts) != len(files):
        raise DataError(f"{oxts_file}: {len(oxts)} OXTS rows for {len(files)} frames")
    calib_file = root / "calib" / f"{name}.txt"
    imu_to_velo = calib_transform(read_calib(calib_file), "Tr_imu_velo", calib_file)
    poses = oxts_to_poses(oxts) @ np.linalg.inv(imu_to_velo)
    return files, relative_to_first(poses)


# The velodyne -> camera-0 transform of KITTI odometry sequence 00, written with generated sequences.
KITTI_VELO_TO_CAM = np.array([
    [7.027555e-03, -9.999753e-01, 2.599616e-05, -7.137748e-03],
    [-2.254837e-03, -4.184312e-05, -9.999972e-01, -7.482656e-02],
    [9.999728e-01, 7.027479e-03, -2.255075e-03, -3.336324e-01],
    [0.0, 0.0, 0.0, 1.0],
])


def write_odometry(sequence: ScanSequence, root: str | Path, name: str = "00",
                   velo_to_cam: np.ndarray = KITTI_VELO_TO_CAM, progress=None) -> Path:
    """Write `sequence` in KITTI odometry layout under `root`; returns the sequence folder."""
    root = Path(root)
    seq = root / "sequences" / name
    (seq / "velodyne").mkdir(parents=True, exist_ok=True)
    (root / "poses").mkdir(parents=True, exist_ok=True)
    tr = " ".join(f"{v:.12e}" for v in velo_to_cam[:3].reshape(-1))
    (seq / "calib.txt").write_text(f"Tr: {tr}\n")
    scans = progress(sequence) if progress else sequence
    for i, scan in enumerate(scans):
        write_bin(seq / "velodyne" / f"{i:06d}.bin", scan.points, scan.intensity)
    write_poses(root / "poses" / f"{name}.txt", sensor_to_camera(relative_to_first(sequence.poses), velo_to_cam))
    return seq
