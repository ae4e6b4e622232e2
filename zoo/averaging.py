"""`WeightAverage`: stochastic weight averaging (SWA) over the last part of a run, on Lightning's callback."""
from __future__ import annotations

from typing import Any

import lightning as L
from lightning.pytorch.callbacks import WeightAveraging
from lightning.pytorch.trainer.states import TrainerFn

from datamodules.errors import DataError


class WeightAverage(WeightAveraging):
    """Validation, checkpoints (`state_dict`) and the final weights are the uniform average of the weights
    after each of the last `share` of the training steps; before that, the weights themselves.

    Lightning's callback would, on loading a checkpoint after fitting (`trainer.test(ckpt_path="best")`),
    put the raw weights back; here only resuming a fit restores them, so the test scores what validation
    chose."""

    def __init__(self, share: float = 0.5, **kwargs: Any) -> None:
        if not 0 < share <= 1:
            raise DataError(f"callbacks.weight_averaging.share={share}: the averaged share of the steps must be "
                            "in (0, 1]; callbacks.weight_averaging=null trains without averaging")
        super().__init__(**kwargs)
        self.share = share

    def on_train_batch_end(self, trainer: L.Trainer, pl_module: L.LightningModule, outputs: Any, batch: Any,
                           batch_idx: int) -> None:
        first = int((1 - self.share) * trainer.estimated_stepping_batches) + 1  # the first averaged step
        if trainer.global_step <= first:
            self._average_model.n_averaged.zero_()  # this step's update copies the weights
        super().on_train_batch_end(trainer, pl_module, outputs, batch, batch_idx)

    def on_load_checkpoint(self, trainer: L.Trainer, pl_module: L.LightningModule,
                           checkpoint: dict[str, Any]) -> None:
        if trainer.state.fn == TrainerFn.FITTING:
            super().on_load_checkpoint(trainer, pl_module, checkpoint)
