"""The Hydra configs: defaults-list order, every experiment's values arriving in the composed config, and
every backbone and head config building its model."""
import subprocess
import sys
from dataclasses import asdict

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate
from omegaconf import OmegaConf

from datamodules.errors import DataError
from tests.conftest import REPO
from zoo.cli.train import build_module
from zoo.models.mining import MiningParams
from zoo.registry import BACKBONES, HEADS

CONF = REPO / "conf"
EXPERIMENTS = sorted(p.stem for p in (CONF / "experiment").glob("*.yaml"))


def _compose(name, *overrides):
    with initialize_config_dir(str(CONF), version_base="1.3"):
        return compose(name, overrides=["paths.cache_dir=/nonexistent", *overrides], return_hydra_config=True)


def _leaves(node, path=()):
    """(key path, value) of every leaf of a config node (keys may hold dots, as sweeper params do)."""
    if OmegaConf.is_dict(node) and len(node):
        for key in node:
            yield from _leaves(node[key], (*path, key))
    else:
        yield path, OmegaConf.to_container(node) if OmegaConf.is_config(node) else node


def _get(cfg, path):
    for key in path:
        cfg = cfg.get(key) if cfg is not None else None
    return OmegaConf.to_container(cfg) if OmegaConf.is_config(cfg) else cfg


@pytest.mark.parametrize("name", sorted(p.stem for p in CONF.glob("*.yaml")))
def test_top_level_configs_list_self_first(name):
    assert OmegaConf.load(CONF / f"{name}.yaml").defaults[0] == "_self_"


@pytest.mark.parametrize("experiment", EXPERIMENTS)
@pytest.mark.parametrize("trainer", ["cpu", "gpu"])
def test_every_experiment_value_arrives(experiment, trainer):
    cfg = _compose("train", f"experiment={experiment}", f"trainer={trainer}")
    _assert_arrives(cfg, experiment)


def _assert_arrives(cfg, experiment):
    """Every value of an experiment's yaml, and of the experiments it includes, is in the composed `cfg`."""
    preset = OmegaConf.load(CONF / "experiment" / f"{experiment}.yaml")
    for entry in preset.pop("defaults", []):  # `override /backbone: towers`: the group's yaml, named so
        if isinstance(entry, str):  # another experiment (`- sampled`), included first
            assert entry in EXPERIMENTS, f"{experiment}.yaml: defaults entry {entry}: no such experiment"
            _assert_arrives(cfg, entry)
            continue
        assert OmegaConf.is_dict(entry), f"{experiment}.yaml: defaults entry {entry}: expected `override /GROUP: X`"
        for key, option in entry.items():
            assert _get(cfg, (key.removeprefix("override /"), "name")) == option, key
    for path, value in _leaves(preset):
        assert _get(cfg, path) == value, path


def test_paper_and_default_schedules():
    paper = _compose("train", "experiment=paper")
    assert (paper.trainer.max_epochs, paper.trainer.max_steps, paper.trainer.val_check_interval) == (5, -1, 0.25)
    assert paper.trainer.check_val_every_n_epoch == 1  # a share of an epoch: Lightning needs epochs counted
    assert paper.scheduler is None and paper.optimizer.lr == 1e-4
    default = _compose("train")
    trainer = default.trainer
    assert (trainer.max_epochs, trainer.max_steps, trainer.val_check_interval) == (-1, 1800, 900)
    assert default.scheduler._target_ == "torch.optim.lr_scheduler.OneCycleLR"
    assert default.compile and default.keep_freed_memory and default.data.worker_nice == 10
    assert paper.mining.weight == 0 and dict(default.mining) == asdict(MiningParams())  # code defaults = config
    assert default.mining.candidates == "other_side"
    assert _compose("train", "experiment=sampled").mining.candidates == "all"
    long = _compose("train", "experiment=long")  # the default recipe, longer
    assert (long.data.negatives, long.data.batch_size, long.mining.candidates, long.trainer.max_steps) == (
        "in_batch", 64, "other_side", 3600)
    assert _compose("train", "experiment=ablation").hydra.sweeper.params["data.channels"].count("[") == 3


def test_the_slurm_launcher_asks_for_the_trainers_nodes_and_devices():
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher", reason="pip install -e '.[cluster]'")
    cfg = _compose("train", "hydra/launcher=slurm", "trainer=ddp", "trainer.devices=4", "trainer.num_nodes=3",
                   "hydra.launcher.partition=gpu")
    launcher = cfg.hydra.launcher
    assert launcher._target_ == "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher"
    assert (launcher.nodes, launcher.tasks_per_node, launcher.gpus_per_node, launcher.partition) == (3, 4, 4, "gpu")
    local = _compose("train", "hydra/launcher=submitit_local").hydra.launcher
    assert local._target_.endswith("LocalLauncher") and local.tasks_per_node == 1


@pytest.mark.parametrize("head", sorted(p.stem for p in (CONF / "head").glob("*.yaml")))
@pytest.mark.parametrize("backbone", sorted(p.stem for p in (CONF / "backbone").glob("*.yaml")))
def test_every_backbone_and_head_config_builds_its_model(backbone, head):
    scales = "[1,1.5]" if backbone == "towers" else "[1]"  # towers: one per scale, two or more
    cfg = _compose("train", f"backbone={backbone}", f"head={head}", f"data.patch.scales={scales}")
    dm = instantiate(cfg.data)
    if head == "towers" and backbone != "towers":  # a head per tower needs towers
        with pytest.raises(DataError, match="head=towers: one head per tower of backbone=towers"):
            build_module(cfg, dm.in_channels, list(dm.channels))
        return
    module = build_module(cfg, dm.in_channels, list(dm.channels))
    assert BACKBONES.name_of(type(module.backbone)) == backbone and HEADS.name_of(type(module.head)) == head
    patches = torch.rand(2, dm.in_channels, 64, 64)
    assert module.eval().embed(patches).shape == (2, module.descriptor_size)


@pytest.mark.parametrize("entry", ["train"])
def test_help_is_the_usage_and_the_groups_not_the_whole_config(entry):
    res = subprocess.run([sys.executable, "-m", f"zoo.{entry}", "--help"], cwd=REPO, capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert lines[0].startswith(f"python -m zoo.{entry} ") and len(lines) <= 120
    assert "backbone: densenet, matchnet, resnet8" in res.stdout and "elevations" not in res.stdout
