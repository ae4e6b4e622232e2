"""Shared test helpers: the real LiDAR samples beside the repository (skipped where absent), tiny data and
training configs, untrained descriptors."""
from __future__ import annotations

import functools
import os
from pathlib import Path

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig

from datamodules.datamodule import PatchPairDataModule
from datamodules.scans.synthetic.sequence import SyntheticSequence
from zoo.descriptors.learned import LearnedDescriptor
from zoo.models.module import DescriptorModule

REPO = Path(__file__).resolve().parents[1]
REAL = Path(os.environ.get("ZOO_REAL_DATA", REPO.parent / "shared" / "data" / "real"))


@pytest.fixture(scope="session")
def real_data() -> Path:
    """`../shared/data/real`; tests that need it skip where a checkout has no `shared/` beside it."""
    if not REAL.is_dir():
        pytest.skip(f"real LiDAR samples not found at {REAL} (set ZOO_REAL_DATA to their folder)")
    return REAL


# The train config on three 5-frame simulated sequences, few pairs, small batches
TINY_DATA = ["data.source.frames=5", "data.sequences.train=[0]", "data.sequences.val=[1]",
             "data.sequences.test=[2]", "data.pairs.test_pairs=256", "data.pairs.val_pairs=128",
             "data.keypoints.radius=1.5", "data.num_workers=0", "data.batch_size=8", "data.eval_batch_size=64"]


# A few training steps, validated twice
SHORT = ["trainer.max_steps=4", "trainer.val_check_interval=2", "trainer.limit_val_batches=1",
         "trainer.enable_model_summary=false", "callbacks.progress_bar.refresh_rate=0",
         "compile=false"]  # eager: torch.compile's seconds would outlast these few steps


def compose_train(cache, run_dir, *overrides):
    """The train config on TINY_DATA, caching in `cache`, writing to `run_dir`, with the hydra config set."""
    with initialize_config_dir(str(REPO / "conf"), version_base="1.3"):
        cfg = compose("train", overrides=[*TINY_DATA, f"paths.cache_dir={cache}", f"paths.output_dir={run_dir}",
                                          "compile=false", *overrides], return_hydra_config=True)
    HydraConfig.instance().set_config(cfg)
    return cfg


# The data record of a 1.6 m two-channel model, as a checkpoint keeps it
DATA = {"name": "test", "sensor": "hdl64e", "patch": {"cube_size": 1.6, "resolution": 64, "frame": "view",
                                                       "grid_factor": 1.0},
        "keypoints": {"radius": 1.5, "min_points": 100}, "channels": ["depth", "intensity"], "trained_on": []}


def untrained(backbone: str, head: str, **patch) -> LearnedDescriptor:
    """Seed-0 weights, fp32; `patch` overrides fields of DATA's patch definition."""
    torch.manual_seed(0)
    in_channels = 2 * len(patch.get("scales", [1.0]))
    module = DescriptorModule({"name": backbone}, {"name": head}, in_channels,
                              data={**DATA, "patch": {**DATA["patch"], **patch}})
    return LearnedDescriptor(module, f"{backbone}+{head}", precision="fp32")


# DataModule settings for few keypoints and pairs
TINY = {"keypoints": {"radius": 1.5}, "pairs": {"test_pairs": 400, "val_pairs": 200}}


def tiny(cache_dir, **kwargs) -> PatchPairDataModule:
    """A DataModule of three 5-frame simulated sequences (train, val, test) with TINY's few pairs."""
    args = {"source": functools.partial(SyntheticSequence, frames=5), "sequence_arg": "seed",
            "sequences": {"train": [0], "val": [1], "test": [2]}, "cache_dir": cache_dir, "num_workers": 0,
            "batch_size": 8, "eval_batch_size": 16, "extract_workers": 1, **TINY, **kwargs}
    return PatchPairDataModule(**args)


def static_offsets(scan, seq):
    """Per return on a static object: distance between its exact surface point and where its reported
    point lands with the frame's pose, and its azimuth (deg)."""
    static = np.isin(scan.object_ids, [k for k, c in seq.object_classes.items() if c != "moving_car"])
    world = scan.points[static].astype(np.float64) @ scan.pose[:3, :3].T + scan.pose[:3, 3]
    azimuth = np.degrees(np.arctan2(scan.points[static, 1], scan.points[static, 0]))
    return np.linalg.norm(world - scan.surface[static], axis=1), azimuth
