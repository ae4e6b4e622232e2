"""`WeightAverage`: stochastic weight averaging (SWA) over the last part of a run, on Lightning's callback."""
from __future__ import annotations

from typing import Any

import lightning as L
from lightning.pytorch.callbacks import WeightAveraging
from lightning.pytorch.trainer.states import TrainerFn

from datamodules.errors import DataError


class WeightAverage(WeightAveraging):
    """Validation, checkpoints (`state_dict`) and the final weights are the uniform average of the weights
    after each of the last `share` of the training steps (BatchNorm statistics averaged too; the learning
    rate schedule is left as it is); before that, the weights themselves. Checkpoints keep the raw weights
    for resuming (`current_model_state`).

    Lightning's callback would, on loading a checkpoint after fitting (`trainer.test(ckpt_path="best")`),
    put the raw weights back; here only resuming a fit or validating restores them (validation swaps the
    average in), so the test and prediction score the checkpoint's average, as validation did."""

    def __init__(self, share: float = 0.5, **kwargs: Any) -> None:
        if isinstance(share, bool) or not isinstance(share, (int, float)) or not 0 < share <= 1:
            raise DataError(f"callbacks.weight_averaging.share={share!r}: the averaged share of the steps must be "
                            "a number in (0, 1]; leave out callbacks=swa to train without averaging")
        super().__init__(**kwargs)
        self.share = share

    def on_train_batch_end(self, trainer: L.Trainer, pl_module: L.LightningModule, outputs: Any, batch: Any,
                           batch_idx: int) -> None:
        steps = trainer.estimated_stepping_batches
        first = steps - round(self.share * steps) + 1  # the first averaged step
        if self._latest_update_step < trainer.global_step <= first:  # a new step, not yet averaged
            self._average_model.n_averaged.zero_()  # its update copies the weights
        super().on_train_batch_end(trainer, pl_module, outputs, batch, batch_idx)

    def on_load_checkpoint(self, trainer: L.Trainer, pl_module: L.LightningModule,
                           checkpoint: dict[str, Any]) -> None:
        if trainer.state.fn in (TrainerFn.FITTING, TrainerFn.VALIDATING):
            super().on_load_checkpoint(trainer, pl_module, checkpoint)
