"""ROS bags as scan sources, read with `rosbags` (pure Python): ROS 1 `.bag` files and ROS 2 bag
directories (sqlite3 or MCAP storage). The frames are the `sensor_msgs/PointCloud2` messages of one topic,
in time order, with poses from a file or from ICP (`datamodules.scans.recorded`).

A cloud needs numeric fields `x`, `y`, `z`; its intensity is the field `intensity_field` names, by
default the first of `intensity` and `reflectivity` that it has (none: 0, with a warning). Float
intensities are read as files are (0-1, or 0-255 scaled to 0-1; others are refused); 8- and 16-bit
unsigned ones are scaled from their type's range (Ouster's 16-bit `reflectivity`: 0-65535), so every frame
of a bag reads alike. Ouster clouds also carry a float `intensity` (the return's signal, in the thousands):
give `intensity_field=reflectivity` for them. Points of invalid returns (NaN) are dropped.
"""
from __future__ import annotations

import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from itertools import islice
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.typesys import Stores, get_typestore

from datamodules.errors import DataError
from datamodules.scans.icp import IcpParams
from datamodules.scans.recorded import RecordedSequence

CLOUD = "sensor_msgs/msg/PointCloud2"
INTENSITY_FIELDS = ("intensity", "reflectivity")
FIELD_TYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}  # PointField datatypes


def is_bag(path: Path) -> bool:
    """A ROS 1 bag file, or a ROS 2 bag directory (holding its `metadata.yaml`)."""
    return path.suffix == ".bag" or (path.is_dir() and (path / "metadata.yaml").is_file())


@contextmanager
def open_bag(path: Path) -> Iterator[AnyReader]:
    """The bag, open for reading (ROS 2 bags without message definitions fall back to ROS 2's standard
    types); a bag that cannot be read is one `DataError`."""
    if not path.exists():
        raise DataError(f"{path}: no such bag (give a ROS 1 .bag file or a ROS 2 bag directory)")
    try:
        reader = AnyReader([path], default_typestore=get_typestore(Stores.LATEST))
        reader.open()
    except AnyReaderError as err:
        raise DataError(f"{path}: not a readable ROS bag ({err})") from None
    try:
        yield reader
    finally:
        reader.close()


def cloud_arrays(msg, source: str, intensity_field: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(points (N, 3) float32, intensity (N,) float32) of a `sensor_msgs/PointCloud2` message; the intensity
    is `intensity_field` (None: the first of `INTENSITY_FIELDS` the cloud has)."""
    fields = {f.name: f for f in msg.fields}
    names = ", ".join(fields) or "none"
    missing = [k for k in "xyz" if k not in fields]
    if missing:
        raise DataError(f"{source}: the PointCloud2 has no field {', '.join(missing)} (fields: {names}); publish "
                        "x, y, z (float) per point")
    order = ">" if msg.is_bigendian else "<"
    count, step = msg.width * msg.height, msg.point_step
    data = np.asarray(msg.data, np.uint8)
    if msg.row_step < msg.width * step or len(data) < msg.height * msg.row_step:
        raise DataError(f"{source}: {len(data)} bytes of data for {msg.height} rows of {msg.row_step} bytes "
                        f"({msg.width} points of {step} bytes each); the message is malformed")
    rows = data[:msg.height * msg.row_step].reshape(msg.height, msg.row_step)[:, :msg.width * step]
    data = np.ascontiguousarray(rows).reshape(-1)

    def column(name: str) -> tuple[np.ndarray, str]:
        f = fields[name]
        kind = FIELD_TYPES.get(f.datatype)
        if kind is None or f.offset + np.dtype(kind).itemsize > step:
            raise DataError(f"{source}: field {name} (datatype {f.datatype}, offset {f.offset}) is not a number "
                            f"within the {step}-byte point")
        dtype = np.dtype(order + kind)
        return np.ndarray((count,), dtype, buffer=data, offset=f.offset, strides=(step,)).astype(np.float32), kind

    points = np.stack([column(k)[0] for k in "xyz"], axis=1)
    name = intensity_field or next((k for k in INTENSITY_FIELDS if k in fields), None)
    if name is None:
        warnings.warn(f"{source}: no {' or '.join(INTENSITY_FIELDS)} field; using 0", stacklevel=2)
        return points, np.zeros(count, np.float32)
    if name not in fields:
        raise DataError(f"{source}: no intensity field {name!r} (fields: {names})")
    intensity, kind = column(name)
    scale = {"u1": 255.0, "u2": 65535.0}.get(kind)  # integer fields: their type's range
    return points, intensity / scale if scale else intensity


def cloud_topic(reader: AnyReader, path: Path, topic: str | None) -> str:
    """`topic`, checked to be a PointCloud2 topic of the bag; None: the bag's one PointCloud2 topic."""
    topics = {name: info.msgtype for name, info in reader.topics.items()}
    clouds = sorted(name for name, msgtype in topics.items() if msgtype == CLOUD)
    if topic is None:
        if len(clouds) != 1:
            raise DataError(f"{path}: {len(clouds)} PointCloud2 topics ({', '.join(clouds) or 'none'}); name one "
                            "(data.topic=..., or topic=... for zoo.match)")
        return clouds[0]
    if topic not in topics:
        raise DataError(f"{path}: no topic {topic!r}; its PointCloud2 topics: {', '.join(clouds) or 'none'}")
    if topics[topic] != CLOUD:
        raise DataError(f"{path}: topic {topic} carries {topics[topic]}, not {CLOUD}; its PointCloud2 topics: "
                        f"{', '.join(clouds) or 'none'}")
    return topic


class RosbagSequence(RecordedSequence):
    """The PointCloud2 messages of one topic of a bag as one sequence, in time order."""

    def __init__(self, path: str | Path, topic: str | None = None, poses: str | Path | None = None,
                 sensor: str = "unknown", icp: IcpParams | dict | None = None, cache_dir: str | Path | None = None,
                 deskew: bool = False, intensity_field: str | None = None):
        self.path, self.intensity_field = Path(path), intensity_field
        with open_bag(self.path) as reader:
            self.topic = cloud_topic(reader, self.path, topic)
            connections = [c for c in reader.connections if c.topic == self.topic]
            self.stamps = np.array(sorted(t for _, t, _ in reader.messages(connections)), np.int64)
        # messages of one timestamp: the n-th of them is read for the n-th frame of that time
        self.ranks = np.arange(len(self.stamps)) - np.searchsorted(self.stamps, self.stamps)
        if not len(self.stamps):
            raise DataError(f"{self.path}: topic {self.topic} holds no messages")
        super().__init__(f"{self.path.stem}{self.topic.replace('/', '_')}", poses, sensor, icp, cache_dir, deskew)

    def __len__(self) -> int:
        return len(self.stamps)

    def read(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        stamp = int(self.stamps[index])
        with open_bag(self.path) as reader:
            connections = [c for c in reader.connections if c.topic == self.topic]
            messages = reader.messages(connections, start=stamp, stop=stamp + 1)
            connection, _, raw = next(islice(messages, int(self.ranks[index]), None))
            msg = reader.deserialize(raw, connection.msgtype)
        return cloud_arrays(msg, self.frame_name(index), self.intensity_field)

    def frame_name(self, index: int) -> str:
        return f"{self.path} {self.topic} frame {index} (t={self.stamps[index] / 1e9:.6f} s)"

    def recording_key(self) -> dict:
        files = sorted(self.path.rglob("*")) if self.path.is_dir() else [self.path]
        return {"bag": [(p.name, p.stat().st_size) for p in files if p.is_file()], "topic": self.topic}


def write_bag(path: str | Path, frames: list[tuple[np.ndarray, np.ndarray]], topic: str = "/points",
              ros: int = 2, period_ns: int = 100_000_000, frame_id: str = "lidar") -> None:
    """Write frames (points (N, 3), intensity (N,) in [0, 1]) as PointCloud2 messages with float32 x, y, z
    and intensity, `period_ns` apart: a ROS 1 `.bag` file (`ros=1`) or a ROS 2 bag directory in MCAP
    storage (`ros=2`), with rosbags' own writers."""
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as Writer2

    store = get_typestore(Stores.ROS1_NOETIC if ros == 1 else Stores.LATEST)
    types = store.types
    fields = [types["sensor_msgs/msg/PointField"](name=k, offset=4 * i, datatype=7, count=1)
              for i, k in enumerate(("x", "y", "z", "intensity"))]
    writer = Writer1(Path(path)) if ros == 1 else Writer2(Path(path), version=9, storage_plugin=StoragePlugin.MCAP)
    serialize = store.serialize_ros1 if ros == 1 else store.serialize_cdr
    with writer:
        connection = writer.add_connection(topic, CLOUD, typestore=store)
        for n, (points, intensity) in enumerate(frames):
            stamp = (n + 1) * period_ns
            data = np.c_[points, intensity].astype("<f4")
            header = types["std_msgs/msg/Header"](
                **({"seq": n} if ros == 1 else {}), frame_id=frame_id,
                stamp=types["builtin_interfaces/msg/Time"](sec=stamp // 10**9, nanosec=stamp % 10**9))
            msg = types["sensor_msgs/msg/PointCloud2"](
                header=header, height=1, width=len(data), fields=fields, is_bigendian=False, point_step=16,
                row_step=16 * len(data), data=data.view(np.uint8).reshape(-1), is_dense=True)
            writer.write(connection, stamp, serialize(msg, CLOUD))
