import numpy as np
import pytest

from datamodules.errors import DataError
from datamodules.pairs import PairParams, evaluation_pairs, negative_pairs, positive_pairs


def test_positives_are_all_pairs_within_tracks():
    track = np.repeat(np.arange(4), 5)
    pos = positive_pairs(track)
    assert len(pos) == 4 * 10
    assert (track[pos[:, 0]] == track[pos[:, 1]]).all() and (pos[:, 0] < pos[:, 1]).all()
    assert len({tuple(p) for p in pos}) == 40


def test_negatives_respect_minimum_distance_and_tracks():
    rng = np.random.default_rng(0)
    track = np.repeat(np.arange(200), 5)
    world = np.repeat(rng.uniform(0, 20, (200, 3)), 5, axis=0)
    group = np.zeros(len(track), int)
    neg = negative_pairs(track, world, group, 5000, 3.0, rng)
    assert (track[neg[:, 0]] != track[neg[:, 1]]).all()
    assert (np.linalg.norm(world[neg[:, 0]] - world[neg[:, 1]], axis=1) >= 3.0).all()


def test_impossible_negatives_fail_clearly():
    track = np.arange(10)
    with pytest.raises(DataError, match="negative_min_distance"):
        negative_pairs(track, np.zeros((10, 3)), np.zeros(10, int), 10, 1.0, np.random.default_rng(0))


def test_evaluation_set_is_half_matching_and_seeded():
    track = np.repeat(np.arange(100), 5)
    world = np.repeat(np.arange(100)[:, None] * [5.0, 0, 0], 5, axis=0)
    group = np.zeros(len(track), int)
    pos = positive_pairs(track)
    a, la = evaluation_pairs(pos, track, world, group, 1000, 2.0, np.random.default_rng(7))
    b, lb = evaluation_pairs(pos, track, world, group, 1000, 2.0, np.random.default_rng(7))
    np.testing.assert_array_equal(a, b)
    assert la.sum() == 500
    assert ((track[a[:, 0]] == track[a[:, 1]]) == (la == 1)).all()


def test_near_miss_negatives_lie_in_their_band_within_one_sequence():
    rng = np.random.default_rng(3)
    track = np.repeat(np.arange(400), 2)
    world = np.repeat(rng.uniform(0, 30, (400, 3)), 2, axis=0)
    group = np.repeat(np.arange(2), 400)  # two sequences with overlapping coordinates
    neg = negative_pairs(track, world, group, 4000, 1.0, rng, max_distance=4.0)
    distance = np.linalg.norm(world[neg[:, 0]] - world[neg[:, 1]], axis=1)
    assert (track[neg[:, 0]] != track[neg[:, 1]]).all() and (group[neg[:, 0]] == group[neg[:, 1]]).all()
    assert distance.min() >= 1.0 and distance.max() <= 4.0
    assert np.percentile(distance, 90) > 3.0  # drawn across the band, not only the nearest partner
    with pytest.raises(DataError, match="negative_min_distance=5.0 to negative_max_distance=6.0"):
        negative_pairs(track, world * 0, group, 10, 5.0, rng, max_distance=6.0)
    with pytest.raises(DataError, match="negative_max_distance=1.0: must exceed"):
        PairParams(negative_min_distance=2.0, negative_max_distance=1.0)
