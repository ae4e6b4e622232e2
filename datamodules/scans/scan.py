"""The `Scan`: one LiDAR sweep in its sensor frame, with its pose in the world."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from datamodules.errors import DataError


@dataclass(frozen=True)
class Scan:
    """One sweep.

    points: (N, 3) float32, sensor frame. intensity: (N,) float32 in [0, 1].
    pose: (4, 4) float64, sensor -> world. sensor: sensor model name.
    The simulator adds per return the id of the object it hit (`object_ids`, (N,) int32) and the
    noise-free hit point in that object's own frame (`surface`, (N, 3) float64), from which it derives
    exact correspondences.
    """

    points: np.ndarray
    intensity: np.ndarray
    pose: np.ndarray
    sensor: str
    object_ids: np.ndarray | None = None
    surface: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.points)

    @property
    def world_points(self) -> np.ndarray:
        """(N, 3) float64 points in the world frame."""
        return self.points.astype(np.float64) @ self.pose[:3, :3].T + self.pose[:3, 3]


def make_scan(points: np.ndarray, intensity: np.ndarray, pose: np.ndarray, sensor: str, source: str,
              **extra: np.ndarray) -> Scan:
    """Build a `Scan`, dropping non-finite points and those at the origin (drivers write no-returns as
    zeros), and rescaling 0-255 intensities to [0, 1] (a scan whose largest intensity exceeds 1); intensities
    outside [0, 255] (16-bit ones, a signed field) are refused, as they would silently read wrong.

    `source` names the file or frame in error messages.
    """
    points = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    intensity = np.asarray(intensity, dtype=np.float32).reshape(-1)
    if len(intensity) != len(points):
        raise DataError(f"{source}: {len(points)} points but {len(intensity)} intensities")
    keep = np.isfinite(points).all(axis=1) & np.isfinite(intensity) & points.any(axis=1)  # (0, 0, 0): no return
    if not keep.any():
        raise DataError(f"{source}: no finite point in this frame (besides no-returns at the origin); remove the "
                        "file or fix its export")
    if not keep.all():
        points, intensity = points[keep], intensity[keep]
        extra = {k: v[keep] for k, v in extra.items()}
    low, high = float(intensity.min()), float(intensity.max())
    if low < 0.0:
        raise DataError(f"{source}: negative intensities (down to {low:g}); give intensities in [0, 1] or [0, 255]")
    if high > 255.0:
        raise DataError(f"{source}: intensities up to {high:g}, above 255 (16-bit? a signal strength?); scale them "
                        "to [0, 1] or [0, 255] first (e.g. divide by 65535), or read another field (a bag: "
                        "intensity_field=reflectivity)")
    if high > 1.0:
        intensity = intensity / 255.0
    return Scan(points=points, intensity=np.clip(intensity, 0.0, 1.0), pose=np.asarray(pose, np.float64),
                sensor=sensor, **extra)
