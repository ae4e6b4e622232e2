import numpy as np
import pytest

from datamodules.errors import DataError
from datamodules.scans.io import write_bin
from datamodules.scans.kitti import KittiSequence, write_odometry
from datamodules.scans.poses import relative_to_first
from datamodules.scans.synthetic.sequence import SyntheticSequence


@pytest.fixture(scope="module")
def simulated():
    return SyntheticSequence("hdl64e", seed=11, frames=4)


def test_odometry_round_trip_keeps_exact_poses(simulated, tmp_path):
    write_odometry(simulated, tmp_path, "03")
    loaded = KittiSequence(tmp_path, 3)
    assert loaded.layout == "odometry" and len(loaded) == 4
    np.testing.assert_allclose(loaded.poses, relative_to_first(simulated.poses), atol=1e-6)
    np.testing.assert_array_equal(loaded[2].points, simulated[2].points)
    np.testing.assert_array_equal(loaded[2].intensity, simulated[2].intensity)


def test_odometry_pose_rows_must_match_frames(simulated, tmp_path):
    write_odometry(simulated, tmp_path, "00")
    (tmp_path / "sequences" / "00" / "velodyne" / "000003.bin").unlink()
    with pytest.raises(DataError, match=r"00\.txt: 4 poses for 3 frames"):
        KittiSequence(tmp_path, 0)


def test_tracking_layout_from_oxts(tmp_path):
    seq = tmp_path / "training"
    velo = seq / "velodyne" / "0002"
    velo.mkdir(parents=True)
    (seq / "oxts").mkdir()
    (seq / "calib").mkdir()
    for i in range(3):
        write_bin(velo / f"{i:06d}.bin", np.ones((10, 3), np.float32) * (i + 1), np.full(10, 0.5, np.float32))
    # Driving east 1 m per frame with heading 0; the velodyne sits 1 m ahead of the IMU, turned 90 degrees.
    lat0 = 48.0
    dlon = np.rad2deg(1.0 / (np.cos(np.deg2rad(lat0)) * 6378137.0))
    oxts = np.zeros((3, 30))
    oxts[:, 0], oxts[:, 1] = lat0, dlon * np.arange(3)
    np.savetxt(seq / "oxts" / "0002.txt", oxts)
    imu_to_velo = np.array([[0.0, 1, 0, -1], [-1, 0, 0, 0], [0, 0, 1, 0]])  # velo = R^T (imu - [1,0,0])
    (seq / "calib" / "0002.txt").write_text("Tr_imu_velo " + " ".join(map(str, imu_to_velo.ravel())) + "\n")
    loaded = KittiSequence(tmp_path, 2)
    assert loaded.layout == "tracking" and loaded.name == "0002"
    # Tr_imu_velo maps the IMU x axis (east, forward) to the velodyne -y axis.
    np.testing.assert_allclose(loaded.poses[2][:3, 3], [0.0, -2.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(loaded.poses[2][:3, :3], np.eye(3), atol=1e-9)


def test_bad_roots(tmp_path):
    with pytest.raises(DataError, match="no such directory"):
        KittiSequence(tmp_path / "nope", 0)
    with pytest.raises(DataError, match="neither KITTI odometry"):
        KittiSequence(tmp_path, 0)
