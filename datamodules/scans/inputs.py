"""One scan from whatever a user has: a frame file (`.bin`, `.pcd`, `.ply`, `.las`, `.laz`), a frame of a
folder of them, or a message of a ROS bag's PointCloud2 topic (a `.bag` file or a ROS 2 bag directory)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from datamodules.errors import DataError
from datamodules.scans.files import frame_files
from datamodules.scans.io import FRAME_SUFFIXES, read_frame
from datamodules.scans.rosbag import RosbagSequence, is_bag
from datamodules.scans.scan import Scan, make_scan


def read_scan(path: str | Path, index: int = 0, topic: str | None = None, key: str = "scan",
              intensity_field: str | None = None) -> Scan:
    """Scan `path` in its sensor frame (pose: identity); `index` picks the frame of a bag or a folder,
    `topic` a bag's PointCloud2 topic (None: its only one), `intensity_field` the bag's field read as
    intensity (`datamodules.scans.rosbag`). `key` names the setting in messages."""
    path = Path(path)
    if is_bag(path):
        seq = RosbagSequence(path, topic=topic, intensity_field=intensity_field)
        return seq.load(_index(index, len(seq), path, key), np.eye(4))
    if path.is_dir():
        files = frame_files(path, key)
        path = files[_index(index, len(files), path, key)]
    elif not path.is_file():
        raise DataError(f"{path}: no such file ({key}); give a frame file ({', '.join(FRAME_SUFFIXES)}), a folder "
                        "of them or a ROS bag")
    points, intensity = read_frame(path)
    return make_scan(points, intensity, np.eye(4), "unknown", str(path))


def _index(index: int, count: int, path: Path, key: str) -> int:
    if not -count <= index < count:
        raise DataError(f"{key}_index={index}: {path} holds {count} frames (0 to {count - 1})")
    return index % count
