import functools

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.errors import InstantiationException
from hydra.utils import instantiate

from datamodules import datamodule
from datamodules.batches import PlacedPairs, PositivePairs
from datamodules.datamodule import PatchPairDataModule
from datamodules.datasets import PairPatches, PatchStore
from datamodules.errors import DataError
from datamodules.patches import PatchParams
from datamodules.scans.synthetic.sequence import SyntheticSequence
from tests.conftest import REPO, tiny


@pytest.fixture(scope="module")
def prepared(tmp_path_factory):
    dm = tiny(tmp_path_factory.mktemp("cache"), negatives="sampled")
    dm.prepare_data()
    dm.setup()
    return dm


def test_training_items_are_balanced_and_carry_their_places(prepared):
    batch = next(iter(prepared.train_dataloader()))
    assert type(batch) is PlacedPairs
    a, b, y, place_a, place_b = batch
    assert a.shape == b.shape == (8, 2, 2, 64, 64) and place_a.shape == place_b.shape == (8, 2, 5)
    assert (y == torch.tensor([1, 0])).all()
    ds = prepared.datasets["train"]
    assert len(ds) == 6 * len(ds.positives)  # an epoch is one pass over the negatives
    track, world = (np.load(prepared.cache_dir / "train" / "000" / f"{k}.npy") for k in ("track", "world"))
    n = 13
    pos, neg = ds.positives[n // ds.ratio], ds.negatives[n]
    *_, item_a, item_b = ds[n]
    for got, obs in ((item_a, [pos[0], neg[0]]), (item_b, [pos[1], neg[1]])):
        np.testing.assert_array_equal(got.numpy(), np.c_[np.zeros(2), track[obs], np.round(world[obs] * 1000)])


def test_in_batch_training_items_are_positive_pairs_alone(prepared):
    dm = tiny(prepared.cache_root.parent)  # the default; the same cache: not part of its key
    dm.setup()
    assert dm.cache_dir == prepared.cache_dir
    batch = next(iter(dm.train_dataloader()))
    assert type(batch) is PositivePairs  # the model tells the kind of batch by its type
    a, b, y, place_a, place_b = batch
    assert a.shape == b.shape == (8, 1, 2, 64, 64) and place_a.shape == place_b.shape == (8, 1, 5)
    assert (y == 1).all()
    ds = dm.datasets["train"]
    assert len(ds) == len(ds.positives)  # an epoch is one pass over the positives
    track = np.load(prepared.cache_dir / "train" / "000" / "track.npy")
    *_, item_a, item_b = ds[13]
    assert item_a[0, 1] == item_b[0, 1] == track[ds.positives[13, 0]] == track[ds.positives[13, 1]]
    few = tiny(prepared.cache_root.parent, batch_size=len(ds) + 1)
    few.setup()
    with pytest.raises(DataError, match=rf"gives {len(ds)} training items \(in_batch negatives\), fewer than "
                                        rf"data.batch_size={len(ds) + 1}"):
        few.train_dataloader()
    with pytest.raises(DataError, match=r"data.negatives=mined: choose one of \['in_batch', 'sampled'\]"):
        tiny(prepared.cache_root.parent, negatives="mined")


def test_places_of_several_sequences_get_their_own_sequence_and_track_ids(prepared):
    dirs = [prepared.cache_dir / split / "000" for split in ("val", "test")]
    sizes = [len(np.load(d / "track.npy")) for d in dirs]
    store = PatchStore(dirs, sizes, ("depth",), PatchParams())
    store.place_base = (3, 100)
    places = store.places(np.array([sizes[0] + 1, 0]))  # the second part's row 1, then the first's row 0
    tracks = [np.load(d / "track.npy") for d in dirs]
    assert places[:, 0].tolist() == [4, 3]
    assert places[:, 1].tolist() == [100 + tracks[0].max() + 1 + tracks[1][1], 100 + tracks[0][0]]
    np.testing.assert_array_equal(places[0, 2:], np.round(np.load(dirs[1] / "world.npy")[1] * 1000))
    assert store.track_count == tracks[0].max() + tracks[1].max() + 2


def test_pairs_follow_tracks_and_distance(prepared):
    store = prepared.store("train")
    arrays = prepared.pair_arrays("train")
    parts = [np.load(prepared.cache_dir / "train" / "000" / f"{k}.npy") for k in ("track", "world")]
    track, world = parts
    pos, neg = arrays["positives"], arrays["negatives"]
    assert (track[pos[:, 0]] == track[pos[:, 1]]).all()
    assert 0.45 < (pos[:, 0] < pos[:, 1]).mean() < 0.55  # either frame first
    assert (track[neg[:, 0]] != track[neg[:, 1]]).all()
    assert (np.linalg.norm(world[neg[:, 0]] - world[neg[:, 1]], axis=1) >= 2.0).all()
    assert len(store) == len(track)


def test_fixed_test_set_is_half_matching_and_from_test_sequences(prepared):
    labels = prepared.pair_arrays("test")["labels"]
    assert len(labels) == 400 and labels.sum() == 200
    assert prepared.stats["test"]["sequences"] == 1


def test_the_test_loader_gives_each_patch_of_the_test_pairs_once(prepared):
    fixed = prepared.datasets["test"]
    patches, index = next(iter(prepared.test_dataloader()))
    assert patches.shape == (16, 2, 64, 64) and index.tolist() == list(range(16))
    items = prepared.test_dataloader().dataset
    assert len(items) == len(np.unique(fixed.pairs)) < 2 * len(fixed)
    assert np.array_equal(items.labels, fixed.labels)
    for n in (0, 1, 57, len(fixed) - 1):  # pair n of the items is pair n of the fixed set
        a, b, _ = fixed[n]
        assert torch.equal(items[items.pairs[n, 0]][0], a[0]) and torch.equal(items[items.pairs[n, 1]][0], b[0])
    first = (items.pairs < 16).all(1)  # the pairs the first batch completes: the first pairs, both labels
    assert first[:8].all() and set(items.labels[first]) == {0, 1}
    twice = PairPatches([fixed, fixed])  # sets one after another (data=mix): the second's items follow
    assert len(twice) == 2 * len(items) and np.array_equal(twice.pairs[len(fixed):], items.pairs + len(items))
    batch = twice.__getitems__([len(items) + 3, 3])
    assert torch.equal(batch[0][0], batch[1][0]) and [i for _, i in batch] == [len(items) + 3, 3]


def test_channels_are_selectable_without_new_extraction(prepared):
    depth = tiny(prepared.cache_root.parent, channels=["depth"])
    assert depth.cache_dir == prepared.cache_dir
    depth.setup()
    a, _, _ = next(iter(depth.val_dataloader()))
    assert a.shape[2] == 1 and depth.in_channels == 1


def test_scales_add_channels_to_the_same_observations(prepared):
    assert "scales" not in prepared._description()["patch"]  # one scale: the cache keys from before scales
    scales = tiny(prepared.cache_root.parent, patch={"scales": [1.0, 1.5]})
    assert scales.cache_dir != prepared.cache_dir
    scales.setup()
    assert scales.in_channels == 4 and scales.store("test").patch.code_channels == 4
    one, two = prepared.store("test"), scales.store("test")
    assert len(one) == len(two)
    index = np.arange(0, len(one), 7)
    np.testing.assert_array_equal(two.codes(index)[:, :2], one.codes(index))
    assert (two.codes(index)[:, 2:] > 0).sum() > (one.codes(index) > 0).sum()  # the larger cube holds more
    a, b, *_ = next(iter(scales.train_dataloader()))
    assert a.shape == b.shape == (8, 1, 4, 64, 64)  # positive pairs (in_batch)


def test_cache_dir_changes_with_the_extraction_version(tmp_path, monkeypatch):
    before = tiny(tmp_path).cache_dir
    monkeypatch.setattr(datamodule, "EXTRACTION_VERSION", datamodule.EXTRACTION_VERSION + 1)
    assert tiny(tmp_path).cache_dir != before


def test_corrupted_cache_is_detected_and_rebuilt(tmp_path):
    dm = tiny(tmp_path)
    dm.prepare_data()
    target = dm.cache_dir / "test" / "000" / "voxel_codes.npy"
    before = np.load(target)
    target.write_bytes(target.read_bytes()[: target.stat().st_size // 2])  # truncate
    again = tiny(tmp_path)
    again.prepare_data()
    np.testing.assert_array_equal(np.load(target), before)
    again.setup()
    assert len(again.datasets["test"]) == 400


def test_interrupted_extraction_restarts_cleanly(tmp_path):
    dm = tiny(tmp_path)
    dm.prepare_data()
    (dm.cache_dir / "meta.json").unlink()  # as if stopped before the end
    leftover = dm.cache_dir / "train" / ".001.tmp-999"
    leftover.mkdir()
    (leftover / "voxel_codes.npy").write_bytes(b"partial")
    again = tiny(tmp_path)
    again.prepare_data()
    assert not leftover.exists() and (again.cache_dir / "meta.json").is_file()


def test_bad_config_values():
    with pytest.raises(DataError, match=r"data.patch.cube_size=0"):
        tiny(None, patch={"cube_size": 0})
    with pytest.raises(DataError, match=r"^data\.patch\.cube_size: Value 'abc' of type 'str' could not be converted"):
        tiny(None, patch={"cube_size": "abc"})
    with pytest.raises(DataError, match=r"^data\.tracks\.gate: unknown key; choose from frames, radius, stride"):
        tiny(None, tracks={"gate": 0.1})
    with pytest.raises(DataError, match=r"^data\.pairs\.test_pairs: Value '1.5' of type 'float' could not be"):
        tiny(None, pairs={"test_pairs": 1.5})
    typed = tiny(None, patch={"cube_size": "2"}, augment={"dropout": "0.1"})  # command-line strings convert
    assert typed.patch.cube_size == 2.0 and type(typed.patch.cube_size) is float and typed.augment.dropout == 0.1
    assert tiny(None, patch={"scales": 1.5}).patch.scales == (1.5,)  # a single value: a list of one
    with pytest.raises(DataError, match=r"^data\.patch\.scales\[1\]: Value 'x' of type 'str' could not be converted"):
        tiny(None, patch={"scales": [1, "x"]})
    with pytest.raises(DataError, match="data.channels"):
        tiny(None, channels=["colour"])
    with pytest.raises(DataError, match=r"data.extract_workers=0: must be >= 1 \(or null for the number of cores\)"):
        tiny(None, extract_workers=0)
    with pytest.raises(DataError, match="data.storage='zip': choose from sparse, dense"):
        tiny(None, storage="zip")
    with pytest.raises(DataError, match="data.patch.resolution=300: at most 256 with data.storage=sparse"):
        tiny(None, patch={"resolution": 300})
    short = tiny(None, source=functools.partial(SyntheticSequence, frames=3))
    with pytest.raises(DataError, match=r"3 frames, but tracking needs at least data.tracks.frames=5"):
        short.prepare_data()


def test_hydra_config_instantiates_the_datamodule(tmp_path):
    with initialize_config_dir(str(REPO / "conf"), version_base="1.3"):
        cfg = compose("prepare", overrides=[f"paths.cache_dir={tmp_path}", "data.source.frames=5",
                                            "data.sequences.train=[3]", "data.sequences.val=[4]",
                                            "data.sequences.test=[5]", "data.pairs.test_pairs=100",
                                            "data.pairs.val_pairs=100", "data.channels=[intensity]",
                                            "data.num_workers=1"], return_hydra_config=True)
        from hydra.core.hydra_config import HydraConfig
        HydraConfig.instance().set_config(cfg)
        dm = instantiate(cfg.data)
    assert isinstance(dm, PatchPairDataModule) and dm.channels == ("intensity",)
    with initialize_config_dir(str(REPO / "conf"), version_base="1.3"):
        bad = compose("prepare", overrides=[f"paths.cache_dir={tmp_path}", "data.patch.cube_size=abc"])
    with pytest.raises(InstantiationException) as err:  # clean_errors prints its DataError cause alone
        instantiate(bad.data)
    assert str(err.value.__cause__).startswith("data.patch.cube_size: Value 'abc' of type 'str' could not be")
    dm.setup()
    a, b, y, *_ = next(iter(dm.train_dataloader()))
    assert a.shape == (64, 1, 2, 64, 64)  # positive pairs; the intensity of the default's two cubes


@pytest.mark.slow  # ICP and a pose graph over real frames: ~25 s on 2 cores
def test_real_folder_with_estimated_poses(real_data, tmp_path):
    from datamodules.scans.folder import FolderSequence

    dm = PatchPairDataModule(source=functools.partial(FolderSequence, cache_dir=tmp_path, sensor="hdl64e"),
                             sequence_arg="root", cache_dir=tmp_path, num_workers=0,
                             sequences={"test": [{"id": str(real_data / "hdl64e_drive_pcd"), "span": [0.0, 0.5]}]},
                             pairs={"test_pairs": 1000})
    dm.prepare_data()
    stats = dm.stats["test"]
    assert stats["tracks"] > 0.15 * stats["keypoints"] and stats["patches"] == 5 * stats["tracks"]  # test gate 0.1 m
