"""The ego vehicle's seeded drive along the street, sampled at the sensor rate."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TrajectoryParams:
    """Ranges of the drive (config key `trajectory`): speed (m/s), lateral weave amplitude (m) and period
    (s), and pitch / roll oscillation amplitude (degrees)."""

    speed: tuple[float, float] = (6.0, 10.0)
    weave: tuple[float, float] = (0.0, 0.5)
    weave_period: tuple[float, float] = (5.0, 15.0)
    tilt_deg: tuple[float, float] = (0.0, 0.5)


def vehicle_poses(times: np.ndarray, lane_y: float, params: TrajectoryParams,
                  rng: np.random.Generator) -> np.ndarray:
    """(T, 4, 4) vehicle->world poses (origin on the road surface) at `times`."""
    speed = rng.uniform(*params.speed)
    amp, period = rng.uniform(*params.weave), rng.uniform(*params.weave_period)
    tilt = np.deg2rad(rng.uniform(*params.tilt_deg, size=2))
    phase = rng.uniform(0.0, 2 * np.pi, 3)
    omega = 2 * np.pi / period
    x = speed * times
    y = lane_y + amp * np.sin(omega * times + phase[0])
    yaw = np.arctan2(amp * omega * np.cos(omega * times + phase[0]), speed)
    pitch = tilt[0] * np.sin(1.3 * omega * times + phase[1])
    roll = tilt[1] * np.sin(0.9 * omega * times + phase[2])
    cy, sy, cp, sp, cr, sr = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch), np.cos(roll), np.sin(roll)
    poses = np.tile(np.eye(4), (len(times), 1, 1))
    poses[:, 0, :3] = np.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], -1)
    poses[:, 1, :3] = np.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], -1)
    poses[:, 2, :3] = np.stack([-sp, cp * sr, cp * cr], -1)
    poses[:, 0, 3], poses[:, 1, 3] = x, y
    return poses
