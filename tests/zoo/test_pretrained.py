"""The pretrained zoo: every shipped model loads, fits its card and describes a scan; a card's command
composes to the card's model; saving keeps the weights (float16 within its rounding)."""
import json
import shlex
import subprocess
import sys

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from datamodules.errors import DataError
from datamodules.patches import PatchParams
from datamodules.scans.synthetic.sequence import SyntheticSequence
from tests.conftest import DATA, REPO, TINY_DATA
from zoo import Descriptor
from zoo.descriptors import pretrained
from zoo.descriptors.learned import LearnedDescriptor
from zoo.evaluation.methods import descriptors
from zoo.models.module import DescriptorModule

SHIPPED = sorted(pretrained.cards())


def test_the_zoo_ships_a_default_model():
    assert pretrained.DEFAULT in SHIPPED and len(SHIPPED) >= 3


@pytest.mark.parametrize("name", SHIPPED)
def test_a_shipped_model_fits_its_card_and_describes_a_scan(name):
    card = pretrained.card(name)
    d = Descriptor.pretrained(name, precision="fp32")
    assert d.patch == card.patch and list(d.channels) == card.model["data"]["channels"]
    first = next(p for k, p in d.module.state_dict().items() if p.ndim == 4)  # the first (tower's) conv's weights
    towers = d.module.backbone.towers  # towers split the channels among them, one scale each
    assert first.shape[1] * towers == len(card.patch.scales) * len(d.channels) == card.model["in_channels"]
    scan = SyntheticSequence("hdl64e", seed=3, frames=1)[0]
    f = d.describe(scan, scan.points[::5000])
    assert f.descriptors.shape == (len(f), d.size) and np.isfinite(f.descriptors).all()
    assert card.commit and card.command.startswith("python -m zoo.train") and 0 < card.fpr95["simulated_test"] < 1


@pytest.mark.parametrize("name", SHIPPED)
def test_a_cards_command_composes_to_its_model(name):
    card = pretrained.card(name)
    overrides = shlex.split(card.command)[3:]  # after `python -m zoo.train`
    with initialize_config_dir(str(REPO / "conf"), version_base="1.3"):
        cfg = compose("train", overrides=overrides)
    composed = {key: OmegaConf.to_container(cfg[key], resolve=True) for key in ("backbone", "head")}
    assert repr(DescriptorModule(**{**card.model, **composed})) == repr(DescriptorModule(**card.model))  # every layer
    assert PatchParams(**{k: tuple(v) if k == "scales" else v for k, v in cfg.data.patch.items()}) == card.patch


@pytest.mark.parametrize("fp16", [True, False])
def test_saved_weights_load_back_as_the_same_descriptor(tmp_path, monkeypatch, fp16):
    monkeypatch.setattr(pretrained, "WEIGHTS", tmp_path)
    torch.manual_seed(0)
    module = DescriptorModule({"name": "resnet8"}, {"name": "hinge"}, data=DATA).eval()
    fields = {"name": "mine", "summary": "s", "command": "python -m zoo.train", "commit": "c", "data": "d",
              "licence": "l", "fpr95": {"simulated_test": 0.5}}
    pretrained.save_pretrained({"hyper_parameters": dict(module.hparams), "state_dict": module.state_dict()}, fields,
                               fp16=fp16)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.safetensors", "mine.yaml"]  # no temporary left
    loaded = LearnedDescriptor.from_checkpoint("pretrained:mine", precision="fp32")
    ours = LearnedDescriptor(module, "ours", precision="fp32")
    patches = torch.rand(8, 2, 64, 64)
    a, b = (d.graph(patches).detach() for d in (loaded, ours))
    torch.testing.assert_close(a, b, atol=0.02 if fp16 else 0.0, rtol=0.01 if fp16 else 0.0)
    assert "pretrained:mine" in loaded.identity


def test_an_unknown_name_lists_the_shipped_ones():
    with pytest.raises(DataError, match=r"pretrained model 'nope' is not shipped; choose from .*default"):
        Descriptor.pretrained("nope")


def test_the_table_lists_every_card():
    text = pretrained.table()
    assert all(f"| `{name}` " in text for name in SHIPPED) and "simulated by this project (MIT)" in text
    assert text.count("(default)") == 1 and f"| `{pretrained.DEFAULT}` (default) |" in text


@pytest.mark.slow
def test_the_cli_prints_every_card(tmp_path):
    res = subprocess.run([sys.executable, "-m", "zoo.pretrained", f"hydra.run.dir={tmp_path}"], cwd=REPO,
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert all(f"| `{name}` " in res.stdout for name in SHIPPED)
    assert json.loads((tmp_path / "metrics.json").read_text())["models"] == len(SHIPPED)


def test_a_shipped_model_is_a_method_by_its_name():
    compared, files = descriptors(["pretrained:default"], [], 1.6)
    (name, d), = compared.items()
    assert name == "DenseNet+MetricHead (1.6+4 m cubes)" and "pretrained:default" in d.identity
    assert [str(p) for p in files[name]] == ["pretrained:default"]


@pytest.mark.slow
def test_eval_scores_a_shipped_model_by_name(tmp_path):
    res = subprocess.run([sys.executable, "-m", "zoo.eval", *TINY_DATA, f"paths.cache_dir={tmp_path / 'cache'}",
                          "ckpts=[pretrained:default]", "handcrafted=[]", "max_pairs=100",
                          f"hydra.run.dir={tmp_path / 'eval'}"], cwd=REPO, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    metrics = json.loads((tmp_path / "eval" / "metrics.json").read_text())
    fpr95 = [v for k, v in metrics.items() if k.startswith("fpr95/DenseNet+MetricHead")]
    assert len(fpr95) == 1 and fpr95[0] < 0.5  # a trained model, far from chance
    assert "pretrained:default" in (tmp_path / "eval" / "report.md").read_text()
