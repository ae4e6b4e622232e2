"""`ScanSequence`: the interface every scan source implements — indexable, iterable scans with poses."""
from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterator

import numpy as np

from datamodules.scans.scan import Scan


class ScanSequence(ABC):
    """An ordered sequence of sweeps with sensor->world poses, one name per sequence."""

    name: str
    sensor: str

    @property
    @abstractmethod
    def poses(self) -> np.ndarray:
        """(N, 4, 4) float64 sensor->world poses, one per frame."""

    @abstractmethod
    def __len__(self) -> int: ...

    @abstractmethod
    def __getitem__(self, index: int) -> Scan: ...

    def __iter__(self) -> Iterator[Scan]:
        return (self[i] for i in range(len(self)))

    def sweep_motion(self, index: int) -> np.ndarray:
        """(4, 4) the sensor's motion over one frame period at frame `index`: the next frame's pose in
        this frame's sensor frame (the previous frame's motion for the last frame)."""
        poses, i = self.poses, self._check_index(index)
        a, b = (i, i + 1) if i + 1 < len(poses) else (max(i - 1, 0), i)
        return np.linalg.inv(poses[a]) @ poses[b]

    def _check_index(self, index: int) -> int:
        if not -len(self) <= index < len(self):
            raise IndexError(f"{self.name}: frame {index} out of range ({len(self)} frames)")
        return index % len(self)
