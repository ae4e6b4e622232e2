"""The training entry point: every backbone x head under Hydra, overfitting, checkpoints, sweeps."""
import json
import re
import subprocess
import sys
import warnings
from copy import deepcopy

import lightning as L
import numpy as np
import pytest
import torch
from hydra.errors import MissingConfigException
from hydra.utils import instantiate
from torch._dynamo.exc import BackendCompilerFailed
from torchmetrics.functional.classification import binary_auroc

from datamodules.batches import PlacedPairs
from datamodules.errors import DataError
from tests.conftest import REPO, SHORT, TINY_DATA, compose_train
from zoo.cli.train import build_module, train
from zoo.models.checkpoints import check_resume, load_module
from zoo.models.metrics import fpr_at_tpr
from zoo.models.mining import MiningParams
from zoo.models.module import DescriptorModule


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("cache")


@pytest.mark.parametrize("backbone", ["densenet", "matchnet", "resnet8"])
@pytest.mark.parametrize("head", ["metric", "hinge"])
def test_every_backbone_and_head_runs_fast_dev_run(backbone, head, cache, tmp_path):
    cfg = compose_train(cache, tmp_path, f"backbone={backbone}", f"head={head}", "+trainer.fast_dev_run=true",
                        "test=false", "scheduler=null")
    metrics = train(cfg)
    assert metrics["steps"] == 1 and metrics["descriptor_size"] == (4096 if backbone == "matchnet" and
                                                                      head == "metric" else 256)


def test_fast_dev_run_tests_the_in_memory_weights(cache, tmp_path):
    metrics = train(compose_train(cache, tmp_path, "+trainer.fast_dev_run=true", "test=true"))
    assert metrics["steps"] == 1 and np.isfinite(metrics["test/fpr95"])
    assert "test FPR95" in (tmp_path / "report.md").read_text()


def _scores(module, dataset, n=128):
    a, b, y = zip(*(dataset[i][:3] for i in range(n)))
    with torch.no_grad():
        s = module.eval()(torch.cat(a), torch.cat(b))
    return s, torch.cat(y)


@pytest.mark.parametrize("precision",  # bf16: descriptors scored outside autocast
                         ["32-true", pytest.param("bf16-mixed", marks=pytest.mark.slow)])
def test_the_test_scores_every_pair_as_the_model_scores_it(cache, tmp_path, precision):
    metrics = train(compose_train(cache, tmp_path, *SHORT, f"trainer.precision={precision}"))
    dm = instantiate(compose_train(cache, tmp_path).data)
    dm.setup()
    fixed = dm.datasets["test"]  # each patch described once in the test loop; here each pair on its own
    s, y = _scores(load_module(tmp_path / "checkpoints" / "best.ckpt"), fixed, n=len(fixed))
    if precision == "32-true":
        assert metrics["test/fpr95"] == pytest.approx(float(fpr_at_tpr(s, y)), abs=0.5 / (y == 0).sum().item())
        assert metrics["test/auc"] == pytest.approx(float(binary_auroc(s.sigmoid(), y)), abs=1e-5)
    else:
        assert abs(metrics["test/auc"] - float(binary_auroc(s.sigmoid(), y))) < 0.02


def test_a_test_limited_to_its_first_batch_scores_the_pairs_they_complete(cache, tmp_path):
    trainer = L.Trainer(limit_test_batches=1, logger=False, enable_progress_bar=False, enable_model_summary=False)
    dm = instantiate(compose_train(cache, tmp_path).data)  # 64 of the test patches
    dm.setup()
    module = build_module(compose_train(cache, tmp_path), dm.in_channels, list(dm.channels))
    metrics = trainer.test(module, datamodule=dm, verbose=False)[0]
    assert np.isfinite(metrics["test/fpr95"])  # positives among the pairs (their negatives: see test_datamodule)


# MatchNet: its metric head learned nothing before the BatchNorm of its descriptor (zoo/models/backbones/matchnet.py)
@pytest.mark.parametrize("backbone, negatives, steps", [
    ("resnet8", "in_batch", 120),  # the default's batches, eager: the default suite's brief case
    pytest.param("resnet8", "in_batch", 400, marks=pytest.mark.slow),  # compiled, as the default trains
    pytest.param("resnet8", "sampled", 400, marks=pytest.mark.slow),
    pytest.param("matchnet", "sampled", 400, marks=pytest.mark.slow)])
def test_a_few_hundred_steps_overfit_a_small_set(cache, tmp_path, backbone, negatives, steps, recwarn):
    items = 32 if negatives == "in_batch" else 16  # 64 patches a step either way
    compiled = negatives == "in_batch" and steps == 400
    cfg = compose_train(cache, tmp_path, f"backbone={backbone}", f"compile={compiled}", f"trainer.max_steps={steps}",
                        f"trainer.val_check_interval={steps}", "trainer.limit_val_batches=1", "test=false",
                        f"data.batch_size={items}", f"data.negatives={negatives}", "scheduler.max_lr=3e-3",
                        "callbacks.progress_bar.refresh_rate=0",
                        "mining.weight=0")  # the pair loss alone, which it must bring down
    dm = instantiate(cfg.data, negatives="sampled")  # scored on the training patches' positive and random pairs
    dm.setup()
    fixed = dm.datasets["train"]
    before = build_module(cfg, dm.in_channels, list(dm.channels))
    s0, y = _scores(before, fixed)
    metrics = train(cfg)
    after = load_module(tmp_path / "checkpoints" / "last.ckpt")
    s1, _ = _scores(after, fixed)
    loss0 = torch.nn.functional.binary_cross_entropy_with_logits(s0, y.float())  # scores: logit differences
    loss1 = torch.nn.functional.binary_cross_entropy_with_logits(s1, y.float())
    assert loss1 < (0.5 if steps == 400 else 0.8) * loss0
    assert fpr_at_tpr(s1, y) < min(0.3 if steps == 400 else 0.5, fpr_at_tpr(s0, y))
    assert metrics["steps"] == steps
    assert not [w for w in recwarn if "torch.compile failed" in str(w.message)]  # compiled, not the fallback


def test_a_failed_compile_warns_and_trains_eagerly(monkeypatch):
    def no_compiler(fn):
        def call(*args):
            raise BackendCompilerFailed(fn, RuntimeError("no C++ compiler"), None)
        return call

    module = DescriptorModule({"name": "resnet8"}, {"name": "hinge"}).eval()  # eval: no dropout draws
    monkeypatch.setattr(torch, "compile", no_compiler)
    module.compile_training()
    x = torch.rand(4, 2, 64, 64)
    with pytest.warns(UserWarning, match=r"(?s)torch.compile failed .*no C\+\+ compiler.*training uncompiled"):
        torch.testing.assert_close(module._train_embed(x), module.embed(x))
    assert module._train_trunk is None  # once: later steps run eagerly without trying again


def test_backbones_that_compiling_slows_train_eagerly():
    for backbone, compiled in (("densenet", True), ("matchnet", False)):
        module = DescriptorModule({"name": "towers", "tower": {"name": backbone}}, {"name": "metric"},
                                  in_channels=4, channels=["depth", "intensity"])
        module.compile_training()
        assert (module._train_trunk is not None) == compiled


def test_a_copy_of_a_compiled_module_leaves_the_compiled_trunk_behind():
    module = DescriptorModule({"name": "resnet8"}, {"name": "hinge"})
    module.compile_training()  # compiles lazily, at the first call
    copy = deepcopy(module)  # as weight averaging copies it
    assert module._train_trunk is not None and copy._train_trunk is None  # not the original's trunk


def test_training_items_carry_places_and_mining_raises_the_loss(cache, tmp_path):
    from hydra.utils import instantiate

    cfg = compose_train(cache, tmp_path, "mining.weight=0.5", "data.negatives=sampled")
    dm = instantiate(cfg.data)
    dm.setup()
    batch = next(iter(dm.train_dataloader()))
    assert type(batch) is PlacedPairs  # data.negatives=sampled: a positive and a negative pair an item
    place_a, place_b = batch.places_a, batch.places_b
    assert place_a.shape == place_b.shape == (8, 2, 5) and place_a.dtype == torch.int64
    gap = torch.linalg.vector_norm((place_a[..., 2:] - place_b[..., 2:]).double(), dim=-1) / 1000
    same_track, same_sequence = (place_a[..., k] == place_b[..., k] for k in (1, 0))
    assert (same_track[:, 0] & (gap[:, 0] <= 0.4)).all()  # positives: one track, observations within 2 gates
    assert (~same_track[:, 1] & (~same_sequence[:, 1] | (gap[:, 1] >= 2.0))).all()  # negatives: other places
    module = build_module(cfg, dm.in_channels, list(dm.channels)).eval()  # no dropout: the same network twice
    module.log = lambda *args, **kwargs: None  # no trainer attached
    mined = module.training_step(batch, 0)
    module.mining = MiningParams(weight=0.0)
    assert mined > module.training_step(batch, 0)
    with pytest.raises(DataError, match="mining: weight=-1"):
        build_module(compose_train(cache, tmp_path, "mining.weight=-1"), 2, ["depth", "intensity"])
    with pytest.raises(DataError, match=r"^mining\.weight: Value 'abc' of type 'str' could not be converted to Float"):
        build_module(compose_train(cache, tmp_path, "mining.weight=abc"), 2, ["depth", "intensity"])


def test_checkpoint_reloads_to_identical_scores_and_refuses_other_models(cache, tmp_path):
    cfg = compose_train(cache, tmp_path, *SHORT)
    metrics = train(cfg)
    assert {"test/fpr95", "test/auc", "val/fpr95_best", "params", "train_seconds"} <= set(metrics)
    for name in ("best.ckpt", "last.ckpt"):
        assert (tmp_path / "checkpoints" / name).is_file()
    assert json.loads((tmp_path / "metrics.json").read_text())["params"] == metrics["params"]
    assert (tmp_path / "roc.png").is_file() and "test FPR95" in (tmp_path / "report.md").read_text()
    a = load_module(tmp_path / "checkpoints" / "last.ckpt")
    b = load_module(tmp_path / "checkpoints" / "last.ckpt")
    channels = a.hparams.in_channels  # two per cube
    x, y = torch.rand(5, channels, 64, 64), torch.rand(5, channels, 64, 64)
    with torch.no_grad():
        torch.testing.assert_close(a(x, y), b(x, y), rtol=0, atol=0)
    last = tmp_path / "checkpoints" / "last.ckpt"
    other = build_module(compose_train(cache, tmp_path, "backbone=resnet8"), channels, ["depth", "intensity"])
    with pytest.raises(DataError, match=r"checkpoint of DenseNet\+MetricHead .* this run builds ResNet8\+MetricHead"):
        check_resume(last, other)
    same = build_module(cfg, channels, ["depth", "intensity"])
    hard_all = build_module(compose_train(cache, tmp_path, "mining.candidates=all"), channels, ["depth", "intensity"])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_resume(last, same)
    with pytest.warns(UserWarning, match=r"trained with MiningParams\(.*candidates='other_side'\), resumed with "
                                         r"MiningParams\(.*candidates='all'\)"):
        check_resume(last, hard_all)
    old = torch.load(last, weights_only=True)
    del old["hyper_parameters"]["mining"]["candidates"]  # as zoo 0.1.0 wrote before mining.candidates
    torch.save(old, tmp_path / "old.ckpt")
    with pytest.raises(DataError, match=r"old.ckpt: its mining settings lack mining.candidates, .* 0.1.0"):
        check_resume(tmp_path / "old.ckpt", same)
    with pytest.raises(DataError, match="checkpoint not found"):
        load_module(tmp_path / "nope.ckpt")


def test_a_schedule_that_would_leave_its_last_steps_unsaved_is_refused(cache, tmp_path):
    cfg = compose_train(cache, tmp_path, "trainer.max_steps=1500", "trainer.val_check_interval=400")
    with pytest.raises(DataError, match=r"trainer.max_steps=1500 is not a multiple of trainer.val_check_interval=400: "
                                        r"the last 300 steps .* trainer.val_check_interval=375\)"):
        train(cfg)


class _Worsening(L.LightningModule):
    """Its `val/fpr95` grows at every validation: the first one stays the best."""

    def __init__(self):
        super().__init__()
        self.w = torch.nn.Linear(1, 1)

    def training_step(self, batch, batch_idx):
        return self.w(batch[0]).square().mean()

    def validation_step(self, batch, batch_idx):
        self.log("val/fpr95", float(self.trainer.global_step))

    def configure_optimizers(self):
        return torch.optim.SGD(self.parameters(), lr=0.01)


def test_last_ckpt_holds_the_newest_weights_when_the_best_is_older(cache, tmp_path):
    from hydra.utils import instantiate

    cfg = compose_train(cache, tmp_path)
    callbacks = [instantiate(cfg.callbacks.model_checkpoint), instantiate(cfg.callbacks.last_checkpoint)]
    data = torch.utils.data.DataLoader(torch.utils.data.TensorDataset(torch.randn(32, 1)), batch_size=4)
    trainer = L.Trainer(max_steps=6, val_check_interval=2, limit_val_batches=1, callbacks=callbacks, logger=False,
                        enable_progress_bar=False, enable_model_summary=False)
    trainer.fit(_Worsening(), data, data)
    step = {name: torch.load(tmp_path / "checkpoints" / f"{name}.ckpt", weights_only=False)["global_step"]
            for name in ("best", "last")}
    assert step == {"best": 2, "last": 6}
    assert sorted(p.name for p in (tmp_path / "checkpoints").iterdir()) == ["best.ckpt", "last.ckpt"]


def test_callbacks_swa_checkpoints_the_average_and_keeps_the_raw_weights(cache, tmp_path):
    metrics = train(compose_train(cache, tmp_path, *SHORT, "trainer.val_check_interval=4", "callbacks=swa"))
    checkpoint = torch.load(tmp_path / "checkpoints" / "best.ckpt", weights_only=False)
    assert checkpoint["global_step"] == 4 and checkpoint["averaging_state"]["n_averaged"] == 2  # steps 3, 4 of 4
    averaged, raw = checkpoint["state_dict"], checkpoint["current_model_state"]
    assert averaged.keys() == raw.keys() and any(not torch.equal(averaged[k], raw[k]) for k in averaged)
    assert np.isfinite(metrics["test/fpr95"])


def test_unknown_backbone_names_the_options(cache, tmp_path):
    with pytest.raises(MissingConfigException, match="backbone/nope"):
        compose_train(cache, tmp_path, "backbone=nope")
    res = subprocess.run([sys.executable, "-m", "zoo.train", "backbone=nope"], cwd=REPO, capture_output=True,
                         text=True, timeout=120)
    assert res.returncode != 0 and "densenet" in res.stderr and "Traceback" not in res.stderr


def _cli(*args, timeout=900):
    return subprocess.run([sys.executable, "-m", "zoo.train", *args], cwd=REPO, capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.slow
def test_resuming_another_backbone_on_the_command_line(cache, tmp_path):
    cfg = compose_train(cache, tmp_path / "a", *SHORT, "test=false")
    train(cfg)
    res = _cli(*TINY_DATA, *SHORT, f"paths.cache_dir={cache}", "backbone=resnet8",
               f"ckpt_path={tmp_path / 'a' / 'checkpoints' / 'last.ckpt'}", f"hydra.run.dir={tmp_path / 'b'}")
    assert res.returncode == 2 and "DenseNet+MetricHead" in res.stderr and "Traceback" not in res.stderr


@pytest.mark.slow
def test_two_config_multirun(cache, tmp_path):
    res = _cli("-m", "backbone=densenet,resnet8", *TINY_DATA, *SHORT, f"paths.cache_dir={cache}",
               f"hydra.sweep.dir={tmp_path}")
    assert res.returncode == 0, res.stderr[-2000:]
    runs = sorted(tmp_path.glob("*/metrics.json"))
    assert len(runs) == 2
    assert all(np.isfinite(json.loads(r.read_text())["test/fpr95"]) for r in runs)


@pytest.mark.slow
@pytest.mark.parametrize("head", ["metric", "hinge"])  # hinge: DDP needs every parameter to get a gradient
def test_two_process_ddp_on_cpu(cache, tmp_path, head):
    res = _cli("trainer=ddp", f"head={head}", *TINY_DATA, *SHORT, f"paths.cache_dir={cache}",
               f"hydra.run.dir={tmp_path}")
    assert res.returncode == 0, res.stderr[-3000:]
    assert sorted(p.name for p in (tmp_path / "checkpoints").glob("*.ckpt")) == ["best.ckpt", "last.ckpt"]
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["steps"] == 4
    dm = instantiate(compose_train(cache, tmp_path / "check").data)
    dm.setup()  # the two ranks described half the test patches each and scored half the pairs each
    s, y = _scores(load_module(tmp_path / "checkpoints" / "best.ckpt"), dm.datasets["test"], n=len(dm.datasets["test"]))
    assert metrics["test/fpr95"] == pytest.approx(float(fpr_at_tpr(s, y)), abs=0.5 / (y == 0).sum().item())


@pytest.mark.slow
def test_ddp_ranks_extract_their_shares_of_a_fresh_cache(tmp_path):
    res = _cli("trainer=ddp", *TINY_DATA, "data.sequences.train=[0,1]", "data.sequences.test=[2,3]", *SHORT,
               "test=false", f"paths.cache_dir={tmp_path / 'cache'}", f"hydra.run.dir={tmp_path / 'run'}")
    assert res.returncode == 0, res.stderr[-3000:]
    # the ranks print at once: their lines may run into each other, so each is read by its own pattern
    shares = dict(re.findall(r"(rank \d of 2): extracting \d+ parts of \w+: (\w+/\d{3}(?:, \w+/\d{3})*)", res.stdout))
    # every other part of train 000-001, val 000, test 000-001 to each rank
    assert shares == {"rank 0 of 2": "train/000, val/000, test/001", "rank 1 of 2": "train/001, test/000"}, res.stdout
    assert json.loads((tmp_path / "run" / "metrics.json").read_text())["steps"] == 4
    meta = next((tmp_path / "cache").rglob("meta.json"))
    written = meta.stat().st_mtime_ns
    again = _cli("trainer=ddp", *TINY_DATA, "data.sequences.train=[0,1]", "data.sequences.test=[2,3]", *SHORT,
                 "test=false", f"paths.cache_dir={tmp_path / 'cache'}", f"hydra.run.dir={tmp_path / 'again'}")
    assert again.returncode == 0, again.stderr[-3000:]
    assert "extracting" not in again.stdout and meta.stat().st_mtime_ns == written  # the finished cache is reused
