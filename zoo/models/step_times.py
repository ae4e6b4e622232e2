"""`StepTimes`: where a training step's wall time goes — in the step (forward, backward, optimizer) or
between steps (waiting for the loader's next batch, logging, validation)."""
from __future__ import annotations

import time

import lightning as L
import numpy as np
from lightning.pytorch.callbacks import Callback


class StepTimes(Callback):
    """Seconds of each training step (batch start to batch end) and of each gap before one; `summary()` gives
    their medians and the share of the training loop's time spent between steps."""

    def __init__(self):
        self.steps: list[float] = []
        self.gaps: list[float] = []
        self._start = self._end = None

    def on_train_batch_start(self, trainer: L.Trainer, module: L.LightningModule, batch, batch_idx: int) -> None:
        self._start = time.perf_counter()
        if self._end is not None:
            self.gaps.append(self._start - self._end)

    def on_train_batch_end(self, trainer: L.Trainer, module: L.LightningModule, outputs, batch, batch_idx: int
                           ) -> None:
        self._end = time.perf_counter()
        self.steps.append(self._end - self._start)

    def on_validation_start(self, trainer: L.Trainer, module: L.LightningModule) -> None:
        self._end = None  # a validation is not a gap between two steps

    def summary(self) -> dict[str, float]:
        """train/step_median_s, train/gap_median_s, train/between_steps_share (of steps and gaps together)."""
        if not self.steps:
            return {}
        steps, gaps = np.array(self.steps[1:] or self.steps), np.array(self.gaps or [0.0])  # the first step compiles
        return {"train/step_median_s": float(np.median(steps)), "train/gap_median_s": float(np.median(gaps)),
                "train/between_steps_share": float(gaps.sum() / (gaps.sum() + steps.sum()))}
