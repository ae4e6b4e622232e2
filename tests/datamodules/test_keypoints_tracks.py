import numpy as np
import pytest

from datamodules.errors import DataError
from datamodules.keypoints import KeypointParams, select_keypoints, uniform_sample
from datamodules.patches import PatchExtractor, PatchParams
from datamodules.scans.scan import Scan
from datamodules.scans.synthetic.sequence import SyntheticSequence
from datamodules.tracks import TrackParams, track, true_match


def test_uniform_sample_keeps_the_point_nearest_each_voxel_centre():
    pts = np.random.default_rng(0).uniform(0, 3, (2000, 3))
    index = uniform_sample(pts, 1.0)
    cells = np.floor(pts / 1.0).astype(int)
    assert len(index) == len(np.unique(cells, axis=0)) == 27
    for i in index:
        same = (cells == cells[i]).all(axis=1)
        dist = np.linalg.norm(pts[same] - (cells[i] + 0.5), axis=1)
        assert np.linalg.norm(pts[i] - (cells[i] + 0.5)) == pytest.approx(dist.min(), abs=1e-12)


def test_keypoints_with_too_few_points_are_dropped():
    dense = np.random.default_rng(1).uniform([9.5, -0.5, -0.5], [10.5, 0.5, 0.5], (3000, 3))
    sparse = np.random.default_rng(2).uniform([-20.5, -0.5, -0.5], [-19.5, 0.5, 0.5], (30, 3))
    pts = np.concatenate([dense, sparse])
    ex = PatchExtractor(pts, np.zeros(len(pts)), PatchParams(cube_size=1.6))
    keys = select_keypoints(pts, ex, KeypointParams(radius=2.0, min_points=100))
    assert len(keys) > 0 and (pts[keys, 0] > 0).all()


def _scan(points, pose=np.eye(4)):
    return Scan(points.astype(np.float32), np.zeros(len(points), np.float32), pose, "test")


def test_exact_poses_in_exact_correspondences_out():
    rng = np.random.default_rng(3)
    world = rng.uniform(-5, 5, (500, 3))
    poses = []
    for i in range(5):
        pose = np.eye(4)
        c, s = np.cos(0.1 * i), np.sin(0.1 * i)
        pose[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
        pose[:3, 3] = [0.8 * i, 0.1 * i, 0.0]
        poses.append(pose)
    # Each frame sees the same world points (shuffled) in its own sensor frame.
    orders = [rng.permutation(500) for _ in range(5)]
    scans = [_scan((world[o] - p[:3, 3]) @ p[:3, :3], p) for o, p in zip(orders, poses)]
    keys = np.arange(0, 500, 7)
    observed = track(scans, keys, radius=0.05)
    assert len(observed) == len(keys)
    for f in range(5):
        np.testing.assert_array_equal(orders[f][observed[:, f]], orders[0][keys])


def test_observations_of_a_track_must_agree_with_each_other():
    far = np.array([[10.0, 0, 0], [-10.0, 0, 0]])
    offsets = [0.0, 0.08, -0.08, 0.0, 0.0]  # frames 1 and 2: each 0.08 m from the keypoint, 0.16 m apart
    scans = [_scan(np.concatenate([[[dx, 0.0, 0.0]], far])) for dx in offsets]
    assert len(track(scans, np.array([0, 1]), radius=0.1)) == 1  # only the far point; the keypoint at 0 drops
    assert len(track(scans, np.array([0, 1]), radius=0.2)) == 2


def test_evaluation_splits_track_with_the_evaluation_gate():
    params = TrackParams(radius=0.2, eval_radius=0.1)
    assert params.split("train").radius == 0.2
    assert params.split("val").radius == params.split("test").radius == 0.1
    with pytest.raises(DataError, match="data.tracks.eval_radius=0: must be > 0"):
        TrackParams(eval_radius=0)


def test_moving_object_keypoints_are_dropped():
    rng = np.random.default_rng(4)
    static = rng.uniform([-5, -5, 0], [5, 5, 0.01], (4000, 3))
    box = rng.uniform([2, 2, 0.5], [3, 3, 1.5], (600, 3))
    scans = [_scan(np.concatenate([static, box + [0.6 * i, 0, 0]])) for i in range(5)]
    observed = track(scans, np.arange(0, 4600, 10), radius=0.2)
    assert len(observed) > 300
    assert (observed[:, 0] < 4000).all()  # no keypoint on the moving box survives


def test_tracks_agree_with_simulator_correspondences():
    seq = SyntheticSequence("hdl64e", seed=8, frames=5)
    scans = list(seq)
    params = PatchParams()
    keys = select_keypoints(scans[0].points, PatchExtractor(scans[0].points, scans[0].intensity, params),
                            KeypointParams())
    observed = track(scans, keys, radius=0.1)
    assert len(observed) > 0.25 * len(keys)
    agree = np.stack([true_match(scans[0], s, observed[:, 0], observed[:, f + 1], 0.2)
                      for f, s in enumerate(scans[1:])])
    assert agree.mean() >= 0.98
    movers = [k for k, v in seq.object_classes.items() if v == "moving_car"]
    assert not np.isin(scans[0].object_ids[observed[:, 0]], movers).any()


def test_track_config_is_checked():
    with pytest.raises(DataError, match="data.tracks.frames=5"):
        TrackParams().windows(3, "short")
    with pytest.raises(DataError, match="data.tracks.frames"):
        TrackParams(frames=1)
