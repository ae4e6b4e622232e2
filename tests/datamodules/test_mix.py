"""Several sources in one run: per-part caches, weighted sampling, one patch definition, data=mix."""
import itertools

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig
from hydra.errors import InstantiationException
from hydra.utils import instantiate

from datamodules.datamodule import PatchPairDataModule
from datamodules.errors import DataError
from datamodules.mix import MixDataModule, PartSampler
from tests.conftest import REPO, tiny
from zoo.cli.train import train


def _part(cache, seeds, **kwargs) -> PatchPairDataModule:
    return tiny(cache, sequences={"train": [seeds[0]], "val": [seeds[1]], "test": [seeds[2]]}, **kwargs)


def test_adding_a_part_extracts_only_that_part(tmp_path):
    first = MixDataModule({"a": _part(tmp_path, (0, 1, 2))}, num_workers=0)
    first.prepare_data()
    meta = first.parts["a"].cache_dir / "meta.json"
    before = meta.stat().st_mtime_ns
    both = MixDataModule({"a": _part(tmp_path, (0, 1, 2)), "b": _part(tmp_path, (3, 4, 5))}, num_workers=0)
    both.setup()
    assert meta.stat().st_mtime_ns == before  # part a was loaded, not extracted again
    assert both.parts["b"].cache_dir != both.parts["a"].cache_dir
    for split in ("val", "test"):  # evaluation sets: both parts', one after the other
        assert len(both.datasets[split]) == sum(len(p.datasets[split]) for p in both.parts.values())
    records = both.model_data("hdl64e")["trained_on"]
    assert sorted(r["id"] for r in records) == [0, 1, 3, 4]  # train and val frames of both parts


def test_part_sampler_draws_parts_then_items_and_takes_any_size():
    torch.manual_seed(0)
    ends = [2**25, 2**25 + 10, 2**25 + 20]  # more items than torch.multinomial takes as categories
    drawn = np.fromiter(itertools.islice(PartSampler(ends, [0.0, 3.0, 1.0]), 4000), int)
    assert (drawn >= 2**25).all() and drawn.max() < ends[-1]
    assert abs((drawn < 2**25 + 10).mean() - 0.75) < 0.03 and len(np.unique(drawn)) == 20
    assert len(PartSampler(ends, [1.0, 1.0, 1.0])) == ends[-1]


def test_training_items_follow_the_weights_not_the_sizes(tmp_path):
    torch.manual_seed(0)
    b = tiny(tmp_path, sequences={"train": [3, 6, 7], "val": [4], "test": [5]})  # ~3x a's training items
    parts = {"a": _part(tmp_path, (0, 1, 2)), "b": b}
    dm = MixDataModule(parts, weights={"a": 3.0, "b": 1.0}, num_workers=0, batch_size=8)
    dm.setup()
    size_a = len(dm.parts["a"].datasets["train"])
    assert len(dm.parts["b"].datasets["train"]) > 2 * size_a
    loader = dm.train_dataloader()
    drawn = np.concatenate([np.fromiter(loader.sampler, int) for _ in range(20)])
    assert abs((drawn < size_a).mean() - 0.75) < 0.03
    a, b, y, *_ = next(iter(loader))
    assert a.shape == (8, 1, 2, 64, 64) and (y == 1).all()  # positive pairs (data.negatives=in_batch)
    stores = [dm.parts[k].datasets["train"].store for k in "ab"]
    places = [store.places(np.arange(len(store))) for store in stores]
    assert (places[0][:, :2].max(0) < places[1][:, :2].min(0)).all()  # parts are other places
    only_b = MixDataModule(parts, weights={"a": 0.0, "b": 1.0}, num_workers=0)
    only_b.setup()
    assert (np.fromiter(only_b.train_dataloader().sampler, int) >= size_a).all()


def test_parts_must_cut_the_same_patches(tmp_path):
    a, b = _part(tmp_path, (0, 1, 2)), _part(tmp_path, (3, 4, 5), patch={"cube_size": 3.2})
    with pytest.raises(DataError, match=r"data\.parts\.b\.patch\.cube_size=3\.2, but data\.parts\.a"):
        MixDataModule({"a": a, "b": b})
    with pytest.raises(DataError, match=r"data\.parts\.b\.channels"):
        MixDataModule({"a": a, "b": _part(tmp_path, (3, 4, 5), channels=["depth"])})
    with pytest.raises(DataError, match=r"data\.parts\.b\.negatives=sampled, but data\.parts\.a\.negatives=in_batch"):
        MixDataModule({"a": a, "b": _part(tmp_path, (3, 4, 5), negatives="sampled")})
    with pytest.raises(DataError, match=r"data\.weights names no part: \['c'\]"):
        MixDataModule({"a": a}, weights={"c": 1.0})
    with pytest.raises(DataError, match=r"weights must be >= 0"):
        MixDataModule({"a": a}, weights={"a": -1.0})


def _compose(cache, run_dir, *overrides):
    with initialize_config_dir(str(REPO / "conf"), version_base="1.3"):
        cfg = compose("train", overrides=["data=mix", f"paths.cache_dir={cache}", f"paths.output_dir={run_dir}",
                                          "compile=false", *overrides], return_hydra_config=True)
    HydraConfig.instance().set_config(cfg)
    return cfg


def test_data_mix_composes_whole_data_configs_as_parts(tmp_path):
    cfg = _compose(tmp_path, tmp_path, "data.parts.real.root=/scans/drive", "data.parts.real.poses=/scans/poses.txt",
                   "+data@data.parts.kitti=kitti", "data.parts.kitti.root=/kitti", "data.weights.real=2")
    dm = instantiate(cfg.data)
    assert isinstance(dm, MixDataModule) and list(dm.parts) == ["sim", "real", "kitti"]
    assert all(isinstance(p, PatchPairDataModule) for p in dm.parts.values())
    assert dm.weights == {"sim": 1.0, "real": 2.0, "kitti": 1.0}
    real = dm.parts["real"]
    assert real.sequences["train"] == [{"id": "/scans/drive", "span": [0.0, 0.5]}]
    assert real.source.keywords["poses"] == "/scans/poses.txt"
    assert dm.parts["kitti"].source.keywords["root"] == "/kitti"
    assert len({p.cache_dir for p in dm.parts.values()}) == 3


def test_a_preset_of_one_source_is_refused_with_the_keys_it_sets(tmp_path):
    cfg = _compose(tmp_path, tmp_path, "data.parts.real.root=/scans/drive", "experiment=paper")
    with pytest.raises(InstantiationException) as err:
        instantiate(cfg.data)
    assert isinstance(err.value.__cause__, DataError)
    assert str(err.value.__cause__).startswith("data=mix takes no data.augment, data.negatives, data.patch: settings "
                                               "of one source")


SIM_PART = ["data.parts.sim.source.frames=5", "data.parts.sim.keypoints.radius=1.5",
            "data.parts.sim.pairs.test_pairs=256", "data.parts.sim.pairs.val_pairs=128"]


def test_training_on_a_simulated_and_a_real_part(real_data, tmp_path):
    pair = real_data / "hdl32e_pair"
    poses = tmp_path / "poses.txt"
    np.savetxt(poses, np.stack([np.eye(4), np.loadtxt(pair / "relative.txt")])[:, :3].reshape(2, 12))
    cfg = _compose(tmp_path / "cache", tmp_path, *SIM_PART, "data.parts.sim.sequences.train=[0]",
                   "data.parts.sim.sequences.val=[1]", "data.parts.sim.sequences.test=[]",
                   f"data.parts.real.root={pair}", f"data.parts.real.poses={poses}",
                   "data.parts.real.source.sensor=hdl32e", "data.parts.real.tracks.frames=2",
                   "data.parts.real.pairs.test_pairs=256", "data.parts.real.keypoints.radius=1.5",
                   "data.parts.real.sequences.train=[]", "data.parts.real.sequences.val=[]",
                   f"data.parts.real.sequences.test=[{pair}]",
                   "data.num_workers=0", "data.batch_size=8", "trainer.max_steps=2", "trainer.val_check_interval=2",
                   "trainer.limit_val_batches=1",
                   "callbacks.progress_bar.refresh_rate=0")
    metrics = train(cfg)  # trains on the simulated part, tests on the real one
    assert metrics["steps"] == 2 and np.isfinite(metrics["test/fpr95"])
    assert "on mix" in (tmp_path / "report.md").read_text()
