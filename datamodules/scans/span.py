"""`FrameSpan`: a contiguous fraction of another sequence (one folder can give train, val and test)."""
from __future__ import annotations

import numpy as np

from datamodules.errors import DataError
from datamodules.scans.scan import Scan
from datamodules.scans.sequence import ScanSequence


class FrameSpan(ScanSequence):
    """Frames from fraction `start` to fraction `stop` of another sequence."""

    def __init__(self, sequence: ScanSequence, start: float, stop: float):
        if not 0.0 <= start < stop <= 1.0:
            raise DataError(f"span [{start}, {stop}] of {sequence.name}: need 0 <= start < stop <= 1")
        n = len(sequence)
        self.base, self.first, self.last = sequence, int(round(start * n)), int(round(stop * n))
        self.name, self.sensor = f"{sequence.name}[{self.first}:{self.last}]", sequence.sensor

    @property
    def poses(self) -> np.ndarray:
        return self.base.poses[self.first:self.last]

    def __len__(self) -> int:
        return self.last - self.first

    def __getitem__(self, index: int) -> Scan:
        return self.base[self.first + self._check_index(index)]
