"""`Ensemble`: members describe the same keypoints, descriptors side by side, scores summed."""
import numpy as np
import pytest
import torch

from datamodules.errors import DataError
from datamodules.scans.synthetic.sequence import SyntheticSequence
from tests.conftest import untrained
from zoo import Descriptor
from zoo.descriptors.ensemble import Ensemble
from zoo.evaluation.methods import method_name


@pytest.fixture(scope="module")
def members():
    return untrained("resnet8", "metric"), untrained("resnet8", "metric", cube_size=2.4)  # only the cubes differ


@pytest.fixture(scope="module")
def scans():
    seq = SyntheticSequence("hdl64e", seed=7, frames=2)
    return seq[0], seq[1]


def test_descriptors_side_by_side_and_scores_summed(members, scans):
    small, large = members
    ensemble = Ensemble([small, large])
    assert ensemble.size == 512 and method_name(ensemble) == \
        "Ensemble[ResNet8+MetricHead, ResNet8+MetricHead (2.4 m cube)]"
    keys = scans[0].points[::2500].astype(np.float64)
    f = ensemble.describe(scans[0], keys)
    a, b = small.describe(scans[0], keys).descriptors, large.describe(scans[0], keys).descriptors
    assert not np.allclose(a[:, :8], b[:, :8])  # the two cubes see different patches
    np.testing.assert_array_equal(f.descriptors, np.concatenate([a, b], axis=1))
    rows = np.roll(np.arange(len(keys)), 1)
    np.testing.assert_allclose(ensemble.score(f.descriptors, f.descriptors[rows]),
                               small.score(a, a[rows]) + large.score(b, b[rows]), rtol=1e-5, atol=1e-5)
    sampled = ensemble.describe(scans[1])  # keypoints sampled as the first member samples them
    np.testing.assert_array_equal(sampled.keypoints, small.describe(scans[1]).keypoints)


def test_match_is_the_mutual_best_of_the_summed_scores(members, scans):
    ensemble = Ensemble(list(members))
    fa, fb = (ensemble.describe(s, s.points[::4000].astype(np.float64)) for s in scans)
    m = ensemble.match(fa, fb, exact=True)
    ensemble.candidates = len(fb)  # every pair a candidate: the members' pair scores, summed, give the same
    fast = ensemble.match(fa, fb)
    np.testing.assert_array_equal(np.c_[fast.a, fast.b], np.c_[m.a, m.b])
    scores = np.zeros((len(fa), len(fb)))
    with torch.no_grad():
        for member, (lo, hi) in zip(members, [(0, 256), (256, 512)]):
            a, b = (torch.from_numpy(f.descriptors[:, lo:hi]) for f in (fa, fb))
            scores += member.pairwise(a, b).numpy()
    best_b, best_a = scores.argmax(1), scores.argmax(0)
    mutual = np.flatnonzero(best_a[best_b] == np.arange(len(fa)))
    np.testing.assert_array_equal(m.a, mutual)
    np.testing.assert_array_equal(m.b, best_b[mutual])
    np.testing.assert_allclose(m.scores, ensemble.score(fa.descriptors[m.a], fb.descriptors[m.b]), atol=1e-3)


def test_one_member_or_foreign_features_are_refused(members, scans):
    with pytest.raises(DataError, match="at least two descriptors, got 1"):
        Ensemble([members[0]])
    ensemble = Ensemble(list(members))
    keys = scans[0].points[::5000].astype(np.float64)
    with pytest.raises(DataError, match=r"features from 'resnet8\+metric'"):  # a member's, not the ensemble's
        ensemble.match(members[0].describe(scans[0], keys), ensemble.describe(scans[0], keys))


def test_learned_and_handcrafted_members_mix(members, scans):
    fpfh = Descriptor.handcrafted("fpfh")
    ensemble = Ensemble([members[0], fpfh])
    assert method_name(ensemble) == "Ensemble[ResNet8+MetricHead, FPFH]"
    points = scans[0].points
    near = (np.abs(points[:, :2] - [8.0, 0.0]) < 3.0).all(1)  # a 6 m square ahead: FPFH's normals cost by the point
    scan = (points[near], scans[0].intensity[near])
    keys = scan[0][::300].astype(np.float64)
    assert len(keys) > 10
    f = ensemble.describe(scan, keys)
    a, b = members[0].describe(scan, keys).descriptors, fpfh.describe(scan, keys).descriptors
    assert f.descriptors.shape == (len(keys), 256 + 33)
    rows = np.roll(np.arange(len(keys)), 1)
    np.testing.assert_allclose(ensemble.score(f.descriptors, f.descriptors[rows]),
                               members[0].score(a, a[rows]) + fpfh.score(b, b[rows]), rtol=1e-5, atol=1e-4)
