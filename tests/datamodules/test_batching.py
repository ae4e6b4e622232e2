import numpy as np
import pytest

from datamodules.batching import PlaceBatches
from datamodules.errors import DataError


def test_place_batches_group_distinct_near_misses_around_places():
    rng = np.random.default_rng(0)
    world = rng.uniform(0, 100, (3000, 3)) * [1, 1, 0.01]
    world[1::2] = world[::2] + 0.05  # every place seen twice: the second sighting is the same place, not a near miss
    track = np.repeat(np.arange(1500), 2)
    group = np.repeat([0, 1], 1500)
    sampler = PlaceBatches(world, group, track, batch_size=64, neighbours=4, radius=4.0, min_distance=1.0, seed=1)
    batches = list(sampler)
    assert len(batches) == len(sampler) == 3000 // 64 and all(len(b) == 64 for b in batches)
    runs = np.array(batches).reshape(-1, 4)
    anchor, others = runs[:, :1], runs[:, 1:]
    distance = np.linalg.norm(world[others] - world[anchor], axis=2)
    band = (distance >= 1.0) & (distance <= 4.0) & (group[others] == group[anchor]) & (track[others] != track[anchor])
    near = band.all(1)
    assert near.mean() > 0.6  # anchors with three near misses get them; the rest random fill-ins
    assert all(len(set(r)) == 4 for r in runs[near])  # distinct, not one neighbour repeated
    assert (distance[~near] > 4.0).mean() > 0.9
    assert not np.array_equal(np.array(list(sampler)), np.array(batches))  # a new draw every epoch


def test_place_batches_config_is_checked():
    with pytest.raises(DataError, match="data.neighbours=3: must be >= 2 and divide data.batch_size=64"):
        PlaceBatches(np.zeros((10, 3)), np.zeros(10), np.arange(10), 64, 3, 4.0, 1.0)
    with pytest.raises(DataError, match="data.neighbour_radius=1.0: must exceed"):
        PlaceBatches(np.zeros((10, 3)), np.zeros(10), np.arange(10), 64, 4, 1.0, 2.0)
