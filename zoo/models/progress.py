"""`StepProgressBar`: Lightning's TQDM bar, whose training total ends where the run does (`max_steps`)."""
from __future__ import annotations

from lightning.pytorch.callbacks import TQDMProgressBar


class StepProgressBar(TQDMProgressBar):
    """Training total: the epoch's batches, capped at those left before `max_steps` (Lightning caps only
    with `max_epochs=-1`), so the time left is the run's."""

    @property
    def total_train_batches(self) -> int | float:
        trainer = self.trainer
        total = trainer.num_training_batches
        if trainer.max_steps > 0:
            return min(total, (trainer.max_steps - trainer.global_step) * trainer.accumulate_grad_batches)
        return total
