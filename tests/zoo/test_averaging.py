"""SWA over the last steps: validation, checkpoints, the test and the weights left after fitting see the mean
of the weights after each of those steps; before them, the weights themselves."""
import lightning as L
import numpy as np
import pytest
import torch
from lightning.pytorch.callbacks import Callback

from datamodules.errors import DataError
from zoo.averaging import WeightAverage


class Line(L.LightningModule):
    """y = w x fitted to y = 3 x by SGD: w moves on every step; validation and test record the w they see."""

    def __init__(self):
        super().__init__()
        self.w = torch.nn.Linear(1, 1, bias=False)
        self.validated, self.tested = [], []

    def training_step(self, batch, batch_idx):
        x, = batch
        return ((self.w(x) - 3 * x) ** 2).mean()

    def validation_step(self, batch, batch_idx):
        self.validated.append((self.trainer.global_step, self.w.weight.item()))

    def test_step(self, batch, batch_idx):
        self.tested.append(self.w.weight.item())

    def configure_optimizers(self):
        return torch.optim.SGD(self.parameters(), lr=0.05)


class Record(Callback):
    """The raw weights after each optimizer step."""

    def __init__(self):
        self.weights = []

    def on_train_batch_end(self, trainer, module, *args):
        self.weights.append(module.w.weight.item())


def test_the_last_half_of_the_steps_is_averaged_everywhere_after_it_starts(tmp_path):
    torch.manual_seed(0)
    data = torch.utils.data.DataLoader(torch.utils.data.TensorDataset(torch.randn(64, 1)), batch_size=4)
    module, record = Line(), Record()
    trainer = L.Trainer(max_steps=8, val_check_interval=2, limit_val_batches=1, limit_test_batches=1,
                        callbacks=[WeightAverage(share=0.5), record], default_root_dir=tmp_path,
                        enable_progress_bar=False, enable_model_summary=False, logger=False)
    trainer.fit(module, data, data)
    raw = torch.tensor(record.weights)
    assert len(raw) == 8 and raw.diff().abs().min() > 1e-4  # every step moved w
    mean = lambda first, last: raw[first - 1:last].mean().item()  # steps first..last, counted from 1
    seen = dict(module.validated[1:])  # [0]: the sanity check
    assert seen[2] == pytest.approx(raw[1].item()) and seen[4] == pytest.approx(raw[3].item())  # before: raw
    assert seen[6] == pytest.approx(mean(5, 6)) and seen[8] == pytest.approx(mean(5, 8))  # steps 5..8 averaged
    assert module.w.weight.item() == pytest.approx(mean(5, 8))
    checkpoint = torch.load(trainer.checkpoint_callback.best_model_path, weights_only=False)
    assert checkpoint["global_step"] == 8
    assert checkpoint["state_dict"]["w.weight"].item() == pytest.approx(mean(5, 8))
    assert checkpoint["current_model_state"]["w.weight"].item() == pytest.approx(raw[-1].item())
    trainer.test(module, data, ckpt_path="best", weights_only=False)
    assert module.tested == [pytest.approx(mean(5, 8))]  # the average, as validated


@pytest.mark.parametrize("share", [0, 1.5])
def test_a_share_outside_zero_to_one_names_the_key(share):
    with pytest.raises(DataError, match=rf"callbacks\.weight_averaging\.share={share}: .* in \(0, 1\]"):
        WeightAverage(share=share)


def test_callbacks_swa_trains_and_tests_the_average(tmp_path_factory, tmp_path):
    from tests.zoo.test_train import SHORT, compose_train
    from zoo.train import train

    metrics = train(compose_train(tmp_path_factory.mktemp("cache"), tmp_path, *SHORT, "callbacks=swa"))
    checkpoint = torch.load(tmp_path / "checkpoints" / "last.ckpt", weights_only=False)
    assert checkpoint["global_step"] == 4 and checkpoint["averaging_state"]["n_averaged"] == 2  # steps 3, 4 of 4
    averaged, raw = checkpoint["state_dict"], checkpoint["current_model_state"]
    assert any(not torch.equal(averaged[k], raw[k]) for k in averaged)
    assert np.isfinite(metrics["test/fpr95"])
