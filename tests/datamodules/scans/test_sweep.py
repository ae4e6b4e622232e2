"""Sweep timing and de-skewing: known motions in, known points out; a raw simulated sweep made straight."""
import numpy as np
import pytest

from datamodules.scans.sweep import deskew, sweep_offsets
from datamodules.scans.synthetic.sequence import SyntheticSequence
from tests.conftest import static_offsets


def test_sweep_offsets_turn_clockwise_from_the_seam_behind():
    azimuth = np.array([0.0, 90.0, 179.9, 180.0, -179.9, -90.0])  # front, left, just left of the seam, ...
    np.testing.assert_allclose(sweep_offsets(azimuth), [0.0, -0.25, -0.5, -0.5, 0.5, 0.25], atol=1e-3)
    np.testing.assert_allclose(sweep_offsets(azimuth, clockwise=False), [0.0, 0.25, 0.5, -0.5, -0.5, -0.25],
                               atol=1e-3)


def test_deskew_moves_each_point_by_its_share_of_the_motion():
    points = np.array([[10.0, 0.0, 0.0], [0.0, 10.0, 0.0], [0.0, -10.0, 1.0]], np.float32)
    np.testing.assert_array_equal(deskew(points, np.eye(4)), points)
    forward = np.eye(4)
    forward[0, 3] = 0.8  # 8 m/s at 10 Hz
    np.testing.assert_allclose(deskew(points, forward), points + np.outer([0.0, -0.25, 0.25], [0.8, 0, 0]), atol=1e-6)
    turn = np.eye(4)
    turn[:2, :2] = [[np.cos(0.1), -np.sin(0.1)], [np.sin(0.1), np.cos(0.1)]]
    left = deskew(points[1:2], turn)[0]  # fired a quarter period early: turned back by 0.025 rad
    np.testing.assert_allclose(left, [10 * np.sin(0.025), 10 * np.cos(0.025), 0.0], atol=1e-5)


def test_a_raw_simulated_sweep_deskewed_with_its_motion_is_straight():
    raw = SyntheticSequence("hdl64e", seed=4, frames=3, motion_distortion=True)
    scan = raw[1]
    before, azimuth = static_offsets(scan, raw)
    straight = type(scan)(**{**scan.__dict__, "points": deskew(scan.points, raw.sweep_motion(1))})
    after, _ = static_offsets(straight, raw)
    side = np.abs(azimuth - 90.0) < 10
    assert np.median(before[side]) > 0.15
    assert np.median(after[side]) < 0.05 and np.median(after) < 0.05
    plain = SyntheticSequence("hdl64e", seed=4, frames=3)
    assert np.percentile(after, 90) == pytest.approx(np.percentile(static_offsets(plain[1], plain)[0], 90), abs=0.03)
