import numpy as np
import pytest

from datamodules.errors import DataError
from datamodules.scans.poses import (EARTH_RADIUS, camera_to_sensor, oxts_to_poses, read_poses,
                                     sensor_to_camera, write_poses)


def _random_pose(rng):
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    pose = np.eye(4)
    pose[:3, :3] = q * np.sign(np.linalg.det(q))
    pose[:3, 3] = rng.normal(size=3) * 10
    return pose


def test_write_read_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    poses = np.stack([_random_pose(rng) for _ in range(5)])
    write_poses(tmp_path / "p.txt", poses)
    np.testing.assert_allclose(read_poses(tmp_path / "p.txt", expected=5), poses, atol=1e-10)


def test_row_count_mismatch_names_file(tmp_path):
    write_poses(tmp_path / "poses.txt", np.tile(np.eye(4), (3, 1, 1)))
    with pytest.raises(DataError, match=r"poses\.txt: 3 poses for 4 frames"):
        read_poses(tmp_path / "poses.txt", expected=4)


def test_camera_sensor_conversion_inverts():
    rng = np.random.default_rng(1)
    tr = _random_pose(rng)
    poses = np.stack([_random_pose(rng) for _ in range(3)])
    np.testing.assert_allclose(camera_to_sensor(sensor_to_camera(poses, tr), tr), poses, atol=1e-9)


def test_oxts_translation_and_heading():
    lat0 = 49.0
    scale = np.cos(np.deg2rad(lat0))
    dlon = np.rad2deg(10.0 / (scale * EARTH_RADIUS))  # 10 m east
    oxts = np.zeros((2, 30))
    oxts[:, 0] = lat0
    oxts[1, 1] = dlon
    oxts[:, 2] = [100.0, 101.0]
    oxts[:, 5] = np.pi / 2  # heading north: x of the vehicle points north
    poses = oxts_to_poses(oxts)
    np.testing.assert_allclose(poses[0], np.eye(4), atol=1e-12)
    # In the first (rotated) frame, 10 m east is -y, the altitude change +z.
    np.testing.assert_allclose(poses[1][:3, 3], [0.0, -10.0, 1.0], atol=1e-6)
