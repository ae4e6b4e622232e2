"""`RecordedSequence`: the frames of a recording (a folder of files, a bag's topic) as one sequence, with
poses from a file or from ICP over the frames.

The poses file holds KITTI 12-number rows in the sensor frame: the pose of each frame in the first
one's frame. Without one, poses come from chained scan-to-scan ICP and are saved under `cache_dir`, keyed
by the recording (`recording_key`) and the ICP settings, so they are computed once. With `deskew`, every
frame is de-skewed with the motion between its pose and the next (`datamodules.scans.sweep`; poses come
from the raw frames); leave it off for recordings that are de-skewed already.
"""
from __future__ import annotations

import hashlib
import json
from abc import abstractmethod
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from datamodules.cache import DEFAULT_CACHE
from datamodules.params import config_params
from datamodules.scans.icp import IcpParams, chain_poses
from datamodules.scans.poses import read_poses, relative_to_first, write_poses
from datamodules.scans.scan import Scan, make_scan
from datamodules.scans.sequence import ScanSequence
from datamodules.scans.sweep import deskew


class RecordedSequence(ScanSequence):
    """Recorded frames; subclasses read frame `index` (`read`) and say what identifies the recording."""

    def __init__(self, name: str, poses: str | Path | None = None, sensor: str = "unknown",
                 icp: IcpParams | dict | None = None, cache_dir: str | Path | None = None, deskew: bool = False):
        self.name, self.sensor, self.deskew = name, sensor, deskew
        self.icp = icp if isinstance(icp, IcpParams) else config_params(IcpParams, icp or {}, "data.source.icp")
        self.cache_dir = Path(cache_dir) if cache_dir else DEFAULT_CACHE
        self.poses_file = Path(poses) if poses else None
        self._poses: np.ndarray | None = None

    @abstractmethod
    def read(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """Frame `index` as recorded: points (N, 3) and intensity (N,)."""

    @abstractmethod
    def frame_name(self, index: int) -> str:
        """Frame `index` in messages: its file, or its bag, topic and time."""

    @abstractmethod
    def recording_key(self) -> dict:
        """What identifies the recorded frames (the key of their estimated poses)."""

    @property
    def poses(self) -> np.ndarray:
        if self._poses is None:
            if self.poses_file is not None:
                self._poses = relative_to_first(read_poses(self.poses_file, expected=len(self)))
            else:
                self._poses = self._estimated_poses()
        return self._poses

    @property
    def estimated_poses_file(self) -> Path:
        """Where ICP poses of this recording are (or will be) saved."""
        key = {**self.recording_key(), "icp": asdict(self.icp)}
        digest = hashlib.sha1(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]
        return self.cache_dir / "poses" / f"{self.name}-{digest}.txt"

    def _estimated_poses(self) -> np.ndarray:
        path = self.estimated_poses_file
        if path.is_file():
            try:
                return read_poses(path, expected=len(self))
            except ValueError:
                path.unlink()  # a damaged cache entry is recomputed, never trusted
        poses = chain_poses(lambda i: self.load(i, np.eye(4)).points, len(self), self.icp,
                            desc=f"ICP poses {self.name}")
        path.parent.mkdir(parents=True, exist_ok=True)
        write_poses(path, poses)
        return poses

    def __getitem__(self, index: int) -> Scan:
        index = self._check_index(index)
        scan = self.load(index, self.poses[index])
        return replace(scan, points=deskew(scan.points, self.sweep_motion(index))) if self.deskew else scan

    def load(self, index: int, pose: np.ndarray) -> Scan:
        """Frame `index` as recorded, with the given pose (used before poses are known)."""
        points, intensity = self.read(index)
        return make_scan(points, intensity, pose, self.sensor, self.frame_name(index))
