"""StepTimes measures the steps and the waits for the loader between them."""
import time

import lightning as L
from lightning.pytorch.demos.boring_classes import BoringModel, RandomDataset
from torch.utils.data import DataLoader

from zoo.models.step_times import StepTimes

STEP, WAIT = 0.03, 0.015


class SlowStep(BoringModel):
    def training_step(self, batch, batch_idx):
        time.sleep(STEP)
        return super().training_step(batch, batch_idx)

    def train_dataloader(self):
        return DataLoader(SlowItems(32, 64), batch_size=None)


class SlowItems(RandomDataset):
    def __getitem__(self, index):
        time.sleep(WAIT)
        return super().__getitem__(index)


def test_step_times_split_steps_from_the_waits_between_them(tmp_path):
    timer = StepTimes()
    trainer = L.Trainer(max_steps=8, callbacks=[timer], logger=False, enable_checkpointing=False,
                        limit_val_batches=0, enable_model_summary=False, enable_progress_bar=False,
                        default_root_dir=tmp_path)
    trainer.fit(SlowStep())
    summary = timer.summary()
    assert len(timer.steps) == 8 and len(timer.gaps) == 7
    assert summary["train/step_median_s"] >= STEP and summary["train/gap_median_s"] >= WAIT
    assert summary["train/gap_median_s"] < summary["train/step_median_s"]  # the loader's wait is not in the step
    assert 0 < summary["train/between_steps_share"] < 1
