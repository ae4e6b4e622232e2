"""Folder source: `.bin`, `.pcd`, `.ply`, `.las` or `.laz` frames in name order, with a poses file or
ICP-estimated poses (`datamodules.scans.recorded`)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from datamodules.scans.files import frame_files
from datamodules.scans.icp import IcpParams
from datamodules.scans.io import read_frame
from datamodules.scans.recorded import RecordedSequence


class FolderSequence(RecordedSequence):
    """All frames of one directory as one sequence."""

    def __init__(self, root: str | Path, poses: str | Path | None = None, sensor: str = "unknown",
                 icp: IcpParams | dict | None = None, cache_dir: str | Path | None = None, deskew: bool = False):
        self.root = Path(root)
        self.files = frame_files(self.root)
        super().__init__(self.root.name, poses, sensor, icp, cache_dir, deskew)

    def __len__(self) -> int:
        return len(self.files)

    def read(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        return read_frame(self.files[index])

    def frame_name(self, index: int) -> str:
        return str(self.files[index])

    def recording_key(self) -> dict:
        return {"files": [(p.name, p.stat().st_size) for p in self.files]}
