import numpy as np
import pytest

from datamodules.errors import DataError
from datamodules.scans import recorded
from datamodules.scans.folder import FolderSequence
from datamodules.scans.icp import IcpParams, motion_errors, refine_poses
from datamodules.scans.io import write_bin
from datamodules.scans.poses import read_poses, relative_to_first, write_poses
from datamodules.scans.synthetic.sequence import SyntheticSequence


@pytest.fixture(scope="module")
def drive(tmp_path_factory):
    """A simulated 6-frame drive written as a folder of .bin files, with its exact poses."""
    root = tmp_path_factory.mktemp("drive")
    seq = SyntheticSequence("hdl64e", seed=21, frames=6)
    for i, scan in enumerate(seq):
        write_bin(root / f"{i:04d}.bin", scan.points, scan.intensity)
    return root, relative_to_first(seq.poses)


def test_missing_and_empty_root(tmp_path):
    with pytest.raises(DataError, match=r"no such directory \(data\.root\)"):
        FolderSequence(tmp_path / "absent")
    with pytest.raises(DataError, match="no frame files"):
        FolderSequence(tmp_path)


def test_poses_file_is_used(drive, tmp_path):
    root, exact = drive
    write_poses(tmp_path / "poses.txt", exact)
    seq = FolderSequence(root, poses=tmp_path / "poses.txt")
    np.testing.assert_allclose(seq.poses, exact, atol=1e-9)
    np.testing.assert_allclose(seq[3].pose, exact[3], atol=1e-9)


def test_poses_file_with_wrong_row_count(drive, tmp_path):
    root, exact = drive
    write_poses(tmp_path / "short.txt", exact[:4])
    with pytest.raises(DataError, match=r"short\.txt: 4 poses for 6 frames"):
        FolderSequence(root, poses=tmp_path / "short.txt").poses


def test_icp_poses_match_exact_and_are_cached(drive, tmp_path, monkeypatch):
    root, exact = drive
    seq = FolderSequence(root, cache_dir=tmp_path, icp=IcpParams())
    trans, rot = motion_errors(seq.poses, exact)
    assert trans.mean() < 0.03 and rot.mean() < 0.1
    assert seq.estimated_poses_file.is_file()
    np.testing.assert_allclose(read_poses(seq.estimated_poses_file), seq.poses, atol=1e-9)

    def fail(*args, **kwargs):
        raise AssertionError("ICP ran again although its poses were cached")

    monkeypatch.setattr(recorded, "chain_poses", fail)
    np.testing.assert_allclose(FolderSequence(root, cache_dir=tmp_path).poses, seq.poses)


def test_icp_settings_are_validated(drive):
    root, _ = drive
    with pytest.raises(DataError, match=r"data\.source\.icp\.method"):
        IcpParams(method="ndt")
    assert FolderSequence(root, icp={"max_distances": 0.5}).icp.max_distances == (0.5,)  # as on the command line
    with pytest.raises(DataError, match=r"^data\.source\.icp\.voxel: Value 'fine' of type 'str' could not be"):
        FolderSequence(root, icp={"voxel": "fine"})
    with pytest.raises(DataError, match=r"^data\.source\.icp\.radius: unknown key; choose from method, voxel"):
        FolderSequence(root, icp={"radius": 1.0})


def test_real_hdl32e_pair_against_its_ground_truth(real_data, tmp_path):
    pair = real_data / "hdl32e_pair"
    seq = FolderSequence(pair, sensor="hdl32e", cache_dir=tmp_path)
    relative = np.loadtxt(pair / "relative.txt")  # pose of 251371071 in the frame of 251370668
    trans, rot = motion_errors(seq.poses, np.stack([np.eye(4), relative]))
    assert trans[0] < 0.1 and rot[0] < 1.0


def _turn(yaw: float, x: float) -> np.ndarray:
    pose = np.eye(4)
    pose[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
    pose[0, 3] = x
    return pose


def test_pose_graph_recovers_exact_poses_from_exact_edges_despite_chained_drift():
    exact = np.stack([_turn(0.02 * k, 0.8 * k) for k in range(12)])
    drifted = np.stack([p @ _turn(0.01 * k, 0.05 * k) for k, p in enumerate(exact)])  # error grows with k
    edges = [(i, j, np.linalg.inv(exact[j]) @ exact[i], np.eye(6) * 1e3)
             for i in range(12) for j in range(max(0, i - 4), i)]
    refined = refine_poses(drifted, edges, IcpParams(block=5))  # three blocks, each from the last's end
    np.testing.assert_allclose(refined, exact, atol=1e-6)
    assert np.abs(drifted - exact).max() > 0.5


def test_window_refinement_is_validated():
    with pytest.raises(DataError, match=r"data\.source\.icp\.window=0"):
        IcpParams(window=0)
