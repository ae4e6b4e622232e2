import numpy as np
import pytest

from datamodules.batching import PlaceBatches
from datamodules.errors import DataError


def test_place_batches_group_pairs_around_places():
    rng = np.random.default_rng(0)
    world = rng.uniform(0, 200, (3000, 3)) * [1, 1, 0.01]
    group = np.repeat([0, 1], 1500)
    sampler = PlaceBatches(world, group, batch_size=64, neighbours=4, radius=4.0, seed=1)
    batches = list(sampler)
    assert len(batches) == len(sampler) == 3000 // 64 and all(len(b) == 64 for b in batches)
    runs = np.array(batches).reshape(-1, 4)
    anchor, others = runs[:, :1], runs[:, 1:]
    has = np.array([(np.linalg.norm(world[group == group[a]] - world[a], axis=1) <= 4.0).sum() > 1 for a in runs[:, 0]])
    near = np.linalg.norm(world[others] - world[anchor], axis=2) <= 4.0
    assert has.mean() > 0.5 and near[has].all() and (group[others] == group[anchor])[has].all()
    assert (others != anchor)[has].all()
    assert np.linalg.norm(world[others] - world[anchor], axis=2)[~has].mean() > 20  # random fill-ins
    assert not np.array_equal(np.array(list(sampler)), np.array(batches))  # a new draw every epoch


def test_place_batches_config_is_checked():
    with pytest.raises(DataError, match="data.neighbours=3: must be >= 2 and divide data.batch_size=64"):
        PlaceBatches(np.zeros((10, 3)), np.zeros(10), 64, 3, 4.0)
