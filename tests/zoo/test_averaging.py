"""SWA over the last steps: validation, checkpoints, the test and the weights left after fitting see the mean
of the weights after each of those steps; before them, the weights themselves."""
import lightning as L
import pytest
import torch
from lightning.pytorch.callbacks import Callback

from datamodules.errors import DataError
from zoo.models.averaging import WeightAverage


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
    """The weights a fit starts from, and the raw weights after each optimizer step."""

    def __init__(self):
        self.start, self.weights = None, []

    def on_train_start(self, trainer, module):
        self.start = module.w.weight.item()

    def on_train_batch_end(self, trainer, module, *args):
        self.weights.append(module.w.weight.item())


def _data():
    torch.manual_seed(0)
    return torch.utils.data.DataLoader(torch.utils.data.TensorDataset(torch.randn(64, 1)), batch_size=4)


def _trainer(tmp_path, max_steps, *callbacks):
    return L.Trainer(max_steps=max_steps, val_check_interval=2, limit_val_batches=1, limit_test_batches=1,
                     callbacks=list(callbacks), default_root_dir=tmp_path, enable_progress_bar=False,
                     enable_model_summary=False, logger=False)


def test_the_last_half_of_the_steps_is_averaged_everywhere_after_it_starts(tmp_path):
    data, module, record = _data(), Line(), Record()
    trainer = _trainer(tmp_path, 8, WeightAverage(share=0.5), record)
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


def test_resuming_carries_the_average_on_from_the_raw_weights(tmp_path):
    data, first, record = _data(), Record(), Record()
    _trainer(tmp_path, 6, WeightAverage(share=0.5), first).fit(Line(), data, data)  # steps 4..6 averaged
    checkpoint = tmp_path / "checkpoints" / "epoch=0-step=6.ckpt"
    module = Line()
    resumed = _trainer(tmp_path / "b", 8, WeightAverage(share=0.5), record)  # of 8 steps: 5..8 averaged
    resumed.fit(module, data, data, ckpt_path=checkpoint, weights_only=False)
    raw = torch.tensor(first.weights + record.weights)
    assert len(raw) == 8 and record.start == pytest.approx(raw[5].item())  # training went on from the raw step 6
    assert module.w.weight.item() == pytest.approx(raw[3:].mean().item())  # the first run's 4..6 kept, + 7, 8


@pytest.mark.parametrize("share", [0, 1.5, "half"])
def test_a_share_outside_zero_to_one_names_the_key(share):
    with pytest.raises(DataError, match=rf"callbacks\.weight_averaging\.share={share!r}: .* a number in \(0, 1\]; "
                                        "leave out callbacks=swa"):
        WeightAverage(share=share)

