"""The training progress bar ends where the run does."""
import lightning as L
import pytest
from lightning.pytorch.demos.boring_classes import BoringModel

from zoo.models.progress import StepProgressBar


@pytest.mark.parametrize("max_steps, max_epochs, last_total", [(5, 1, 5), (70, 2, 6), (-1, 1, 64)])
def test_bar_total_stops_at_max_steps(max_steps, max_epochs, last_total, tmp_path):
    bar = StepProgressBar()  # BoringModel: 64 training batches an epoch
    trainer = L.Trainer(max_steps=max_steps, max_epochs=max_epochs, callbacks=[bar], logger=False,
                        enable_checkpointing=False, limit_val_batches=0, enable_model_summary=False,
                        default_root_dir=tmp_path)
    trainer.fit(BoringModel())
    assert bar.train_progress_bar.total == last_total
    assert bar.train_progress_bar.n == last_total
