"""`SyntheticSequence`: a simulated drive — a seeded street, a seeded trajectory, a sensor model.

A sequence is fully determined by (seed, sensor, scene and trajectory parameters, frames); frame i
is generated on demand with its own seeded noise, so frames can be read in any order. The world frame is
the street's; `poses` are exact sensor->world poses at `rate_hz`. With `motion_distortion`, the sensor
turns clockwise through one sweep per frame period while the car moves, seam behind the car: pose i
is the pose when it faces forward (mid-sweep), and every column is fired and reported from the pose at
its own time (a raw sweep, `datamodules.scans.sweep`; real drives move ~1 m per sweep). Moving cars
stay at their pose of the frame time: only the sensor's own motion skews the sweep.
"""
from __future__ import annotations

from functools import cached_property

import numpy as np
import open3d as o3d

from datamodules.errors import DataError
from datamodules.scans.scan import Scan
from datamodules.scans.sensor import Sensor, load_sensor
from datamodules.scans.sequence import ScanSequence
from datamodules.scans.sweep import sweep_offsets
from datamodules.scans.synthetic.lidar import LidarSimulator
from datamodules.scans.synthetic.street import Street, StreetParams, build_street
from datamodules.scans.synthetic.trajectory import TrajectoryParams, vehicle_poses


class SyntheticSequence(ScanSequence):
    """A simulated sequence of `frames` sweeps."""

    def __init__(self, sensor: str | Sensor = "hdl64e", seed: int = 0, frames: int = 20,
                 scene: StreetParams | dict | None = None, trajectory: TrajectoryParams | dict | None = None,
                 rate_hz: float = 10.0, motion_distortion: bool = False):
        self.sensor_model = sensor if isinstance(sensor, Sensor) else load_sensor(sensor)
        self.sensor = self.sensor_model.name
        if frames < 1:
            raise DataError(f"frames={frames}: a sequence needs at least one frame")
        self.seed, self.frames, self.rate_hz = int(seed), int(frames), rate_hz
        self.motion_distortion = motion_distortion
        self.scene_params = scene if isinstance(scene, StreetParams) else StreetParams(**_tuples(scene))
        self.trajectory_params = (trajectory if isinstance(trajectory, TrajectoryParams)
                                  else TrajectoryParams(**_tuples(trajectory)))
        self.name = f"{self.sensor}-seed{self.seed}"
        self.times = np.arange(self.frames) / rate_hz

    @cached_property
    def street(self) -> Street:
        length = self.trajectory_params.speed[1] * self.times[-1]
        return build_street(length, self.scene_params, np.random.default_rng([self.seed, 0]))

    @cached_property
    def poses(self) -> np.ndarray:
        return self.sensor_poses(self.times)

    def sensor_poses(self, times: np.ndarray) -> np.ndarray:
        """(T, 4, 4) exact sensor->world poses at any `times` (s) of the drive."""
        rng = np.random.default_rng([self.seed, 1])  # the same drive at every call
        vehicle = vehicle_poses(np.asarray(times, np.float64), -self.street.half_width / 2, self.trajectory_params,
                                rng)
        mount = np.eye(4)
        mount[2, 3] = self.sensor_model.mount_height
        return vehicle @ mount

    def column_poses(self, index: int) -> np.ndarray:
        """(columns, 4, 4) sensor poses at the firing time of each column of sweep `index`."""
        s = self.sensor_model
        offsets = sweep_offsets(s.azimuth_step_deg * np.arange(s.columns))
        return self.sensor_poses(self.times[index] + offsets / self.rate_hz)

    @cached_property
    def simulator(self) -> LidarSimulator:
        static = self.street.static
        first_mover_id = int(static.object_ids.max()) + 1
        movers = [(m.mesh, first_mover_id + k) for k, m in enumerate(self.street.movers)]
        return LidarSimulator(self.sensor_model, static, movers)

    @property
    def object_classes(self) -> dict[int, str]:
        """Object id -> class name (road, building, car, moving_car, ...)."""
        classes = dict(self.street.static.classes)
        for _, object_id in self.simulator.movers:
            classes[object_id] = "moving_car"
        return classes

    def __len__(self) -> int:
        return self.frames

    def __getitem__(self, index: int) -> Scan:
        index = self._check_index(index)
        rng = np.random.default_rng([self.seed, 2, index])
        mover_poses = [m.pose(self.times[index]) for m in self.street.movers]
        pose = self.column_poses(index) if self.motion_distortion else self.poses[index]
        sweep = self.simulator.sweep(pose, mover_poses, rng)
        return Scan(points=sweep.points, intensity=sweep.intensity, pose=self.poses[index], sensor=self.sensor,
                    object_ids=sweep.object_ids, surface=sweep.surface)

    @staticmethod
    def exact_correspondences(a: Scan, b: Scan, indices: np.ndarray, max_distance: float = 0.1) -> np.ndarray:
        """For points `indices` of scan `a`, the index of the return in `b` on the same object whose exact
        surface point is nearest, or -1 where none lies within `max_distance` (m)."""
        offset = 1e4  # separates objects: no two objects' surface points are compared
        keys_b = b.surface + np.outer(b.object_ids, [offset, 0.0, 0.0])
        keys_a = a.surface[indices] + np.outer(a.object_ids[indices], [offset, 0.0, 0.0])
        nns = o3d.core.nns.NearestNeighborSearch(o3d.core.Tensor(keys_b))
        nns.knn_index()
        found, dist2 = nns.knn_search(o3d.core.Tensor(keys_a), 1)
        found, dist2 = found.numpy()[:, 0].astype(np.int64), dist2.numpy()[:, 0]
        return np.where(dist2 <= max_distance ** 2, found, -1)


def _tuples(params: dict | None) -> dict:
    """Config lists (ranges) as tuples, so parameter objects stay hashable and immutable."""
    return {k: tuple(v) if isinstance(v, (list, tuple)) else v for k, v in dict(params or {}).items()}
