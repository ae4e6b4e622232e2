"""The timing of a spinning sweep, and undoing the motion within it (de-skewing).

A spinning LiDAR fires each column at its own time: it turns (clockwise seen from above, as Velodyne
sensors do) through one revolution per frame period, with the seam behind the vehicle, so a frame's pose
is the pose when the sensor faces forward (KITTI's convention, mid-sweep). A raw sweep reports each point
in the sensor frame of its firing time; at 8 m/s the two ends of the seam are 0.8 m apart. De-skewing
moves every point into the sensor frame of the frame's pose, from the sensor's motion over one period
(constant velocity within the sweep). The spin direction is a parameter; the seam behind, one sweep per
frame and consecutive frames being consecutive sweeps are assumed.
"""
from __future__ import annotations

import numpy as np


def sweep_offsets(azimuth_deg: np.ndarray, clockwise: bool = True) -> np.ndarray:
    """Firing time of each azimuth (deg, 0 = forward, 90 = left) relative to the forward-facing moment,
    in frame periods, in [-0.5, 0.5)."""
    behind = np.mod(180.0 - azimuth_deg if clockwise else 180.0 + azimuth_deg, 360.0) / 360.0
    return behind - 0.5


def deskew(points: np.ndarray, motion: np.ndarray, clockwise: bool = True) -> np.ndarray:
    """`points` (N, 3) of a raw sweep in the sensor frame of the frame's pose. `motion` (4, 4): the pose
    one frame period later in the frame's sensor frame; each point moves by the share of it that elapsed
    between its firing and the frame's pose (screw-free interpolation: rotation about a fixed axis,
    translation along a line)."""
    p = np.asarray(points, np.float64)
    s = sweep_offsets(np.degrees(np.arctan2(p[:, 1], p[:, 0])), clockwise)[:, None]
    rotation, translation = motion[:3, :3], motion[:3, 3]
    angle = np.arccos(np.clip((np.trace(rotation) - 1) / 2, -1.0, 1.0))
    if angle > 1e-12:  # Rodrigues: each point turned by its share of the angle about the motion's axis
        axis = np.array([rotation[2, 1] - rotation[1, 2], rotation[0, 2] - rotation[2, 0],
                         rotation[1, 0] - rotation[0, 1]]) / (2 * np.sin(angle))
        c, sn = np.cos(s * angle), np.sin(s * angle)
        p = p * c + np.cross(axis, p) * sn + axis * (p @ axis)[:, None] * (1 - c)
    return (p + s * translation).astype(points.dtype)
