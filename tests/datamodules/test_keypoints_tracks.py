import numpy as np
import pytest

from datamodules.errors import DataError
from datamodules.keypoints import KeypointParams, height_above_ground, select_keypoints, uniform_sample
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


def test_min_height_drops_keypoints_on_the_ground_of_a_sloping_street():
    rng = np.random.default_rng(4)
    ground = rng.uniform([-10, -10, 0], [10, 10, 0], (20000, 3))
    ground[:, 2] = 0.1 * ground[:, 0]  # a 10 % slope: 2 m of height across the scan
    pole = rng.uniform([3.0, 3.0, 0.0], [3.2, 3.2, 3.0], (3000, 3))
    pole[:, 2] += 0.3
    pts = np.concatenate([ground, pole])
    height = height_above_ground(pts, np.array([[-8.0, 0, -0.8], [8.0, 0, 0.8], [3.1, 3.1, 2.8]]))
    np.testing.assert_allclose(height, [0.0, 0.0, 2.5], atol=0.3)
    ex = PatchExtractor(pts, np.zeros(len(pts)), PatchParams(cube_size=1.6))
    keys = select_keypoints(pts, ex, KeypointParams(radius=1.0, min_points=1, min_height=0.5))
    assert len(keys) > 0 and (keys >= len(ground)).all()


def _poses_along_x(steps: list[float]) -> np.ndarray:
    poses = np.tile(np.eye(4), (len(steps) + 1, 1, 1))
    poses[:, 0, 3] = np.r_[0.0, np.cumsum(steps)]
    return poses


def test_wide_baseline_windows_take_the_first_frame_far_enough_from_the_last():
    poses = _poses_along_x([1.0] * 20)  # frame f at x = f
    assert TrackParams(frames=3, stride=10, min_baseline=4.0).windows(poses, "s") == [[0, 4, 8], [10, 14, 18]]
    assert TrackParams(frames=2, stride=1).windows(poses[:4], "s") == [[0, 1], [1, 2], [2, 3]]
    both = TrackParams(frames=3, stride=10, min_baseline=[0, 4.0])  # consecutive windows, then the wide ones
    assert both.windows(poses, "s") == [[0, 1, 2], [10, 11, 12], [0, 4, 8], [10, 14, 18]]


def test_wide_baseline_tracks_see_one_surface_point_from_distant_sensors():
    seq = SyntheticSequence(seed=7, frames=24)
    params = TrackParams(frames=2, min_baseline=12.0, stride=24)
    (frames,) = params.windows(seq.poses, seq.name)
    assert np.linalg.norm(seq.poses[frames[1], :3, 3] - seq.poses[frames[0], :3, 3]) >= 12.0
    scans = [seq[f] for f in frames]
    observed = track(scans, uniform_sample(scans[0].points, 1.0), 0.15)
    assert len(observed) > 100
    # both observations within the gate of one surface point: their exact points within twice the gate
    assert true_match(scans[0], scans[1], observed[:, 0], observed[:, 1], 0.3).mean() >= 0.99
    assert true_match(scans[0], scans[1], observed[:, 0], observed[:, 1], 0.15).mean() >= 0.9


def test_track_config_is_checked():
    with pytest.raises(DataError, match="data.tracks.frames=5"):
        TrackParams().windows(np.tile(np.eye(4), (3, 1, 1)), "short")
    with pytest.raises(DataError, match="sequence s: its sensor travels 20.0 m.*min_baseline=15 m"):
        TrackParams(frames=3, min_baseline=15.0).windows(_poses_along_x([1.0] * 20), "s")
    for bad in (-1.0, [], [0, -2], "far"):
        with pytest.raises(DataError, match="min_baseline=.*give one or more distances >= 0"):
            TrackParams(min_baseline=bad)
    with pytest.raises(DataError, match="data.tracks.frames"):
        TrackParams(frames=1)
