"""Whole-scan registration: pair selection, a known motion recovered, bad values, the entry point."""
import json
import subprocess
import sys

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from datamodules.errors import DataError
from datamodules.scans.scan import Scan
from datamodules.scans.synthetic.sequence import SyntheticSequence
from tests.conftest import REPO, untrained
from zoo import Descriptor
from zoo.evaluation.registration import distant_pairs, register_pair, turned
from zoo.registration.motion import RansacParams
from zoo.registration.pair import RegistrationParams


def test_pairs_take_the_first_frame_far_enough_away():
    poses = np.repeat(np.eye(4)[None], 30, 0)
    poses[:, 0, 3] = 0.8 * np.arange(30)  # 0.8 m per frame
    pairs = distant_pairs(poses, 10.0)
    assert pairs[0] == (0, 13) and pairs[-1] == (16, 29) and len(pairs) == 17


@pytest.mark.parametrize("icp,matching", [(False, {}), (True, {}), (False, {"mutual": False, "top_k": 3}),
                                          (False, {"top_k": 3})])
def test_a_scan_moved_by_a_known_motion_is_registered(icp, matching):
    a = SyntheticSequence("hdl64e", seed=4, frames=1)[0]
    motion = np.eye(4)
    motion[:3, :3] = Rotation.from_euler("z", 20, degrees=True).as_matrix()
    motion[:3, 3] = [3.0, -1.0, 0.2]
    inv = np.linalg.inv(motion)  # b's points are a's seen from the moved sensor: p_a = motion @ p_b
    b = Scan((a.points @ inv[:3, :3].T + inv[:3, 3]).astype(np.float32), a.intensity, np.eye(4), "hdl64e")
    keys_a = a.points[::300].astype(np.float64)  # a denser target: every other one is a source keypoint's
    keys_b = keys_a[::2] @ inv[:3, :3].T + inv[:3, 3]
    r = register_pair(Descriptor.handcrafted("shot", radius=1.6), a, b, (keys_a, keys_b), motion,
                      RansacParams(threshold=0.1), RegistrationParams(icp=icp, **matching))
    assert r.success(RegistrationParams()) and r.rte < 0.05 and r.rre < 0.5 and r.inliers >= 3
    if not matching.get("mutual", True):  # one-way: every source keypoint keeps its 3 best
        assert r.matches == 3 * len(keys_b)
    # exact keypoints and RANSAC's motion ~ the true one: its inliers are true matches (not so in general)
    assert r.inliers <= r.true_matches <= r.matches and r.true_matches >= 0.9 * r.inliers


def test_a_turned_scan_keeps_its_world_points_and_a_known_yaw_is_registered():
    seq = SyntheticSequence("hdl64e", seed=4, frames=1)
    a = seq[0]
    b = turned(a, np.deg2rad(130.0))
    world = lambda s: s.points.astype(np.float64) @ s.pose[:3, :3].T + s.pose[:3, 3]  # noqa: E731
    np.testing.assert_allclose(world(b), world(a), atol=1e-4)
    assert np.abs(b.points - a.points).max() > 10  # the sensor frame did turn
    truth = np.linalg.inv(a.pose) @ b.pose
    keys = a.points[::300].astype(np.float64)
    r = register_pair(Descriptor.handcrafted("shot", radius=1.6), a, b, (keys, keys @ truth[:3, :3]), truth,
                      RansacParams(threshold=0.1), RegistrationParams(icp=False))
    assert r.success(RegistrationParams()) and r.rre < 0.5


@pytest.mark.parametrize("degrees", [130.0, -70.0])
def test_a_scene_frame_model_finds_the_quarter_turn_of_a_turned_scan(degrees):
    a = SyntheticSequence("hdl64e", seed=4, frames=1)[0]
    b = turned(a, np.deg2rad(degrees))
    truth = np.linalg.inv(a.pose) @ b.pose
    keys = a.points[::400].astype(np.float64)
    # Untrained weights: the same patches give the same descriptors, so only the right quarter turn registers.
    d = untrained("resnet8", "hinge", frame="scene")
    r = register_pair(d, a, b, (keys, keys @ truth[:3, :3]), truth, RansacParams(threshold=0.1),
                      RegistrationParams(icp=False))
    assert r.success(RegistrationParams()) and r.rre < 0.5 and r.inliers == r.matches
    assert r.turn == int((degrees + 45.0) // 90.0)  # this scan's walls run within a degree of its x axis
    one = register_pair(d, a, b, (keys, keys @ truth[:3, :3]), truth, RansacParams(threshold=0.1),
                        RegistrationParams(icp=False, turns=1))  # b's frame as chosen, a quarter turn off
    assert one.inliers < 0.1 * r.inliers


def test_bad_values_and_pairs_that_do_not_exist(tmp_path):
    with pytest.raises(DataError, match=r"registration.icp_voxel=0: must be > 0 \(m\)"):
        RegistrationParams(icp_voxel=0)
    with pytest.raises(DataError, match="registration.top_k=0: must be >= 1"):
        RegistrationParams(top_k=0)
    with pytest.raises(DataError, match=r"registration.turns=0: must be 1, 2, 3 or 4"):
        RegistrationParams(turns=0)
    res = subprocess.run([sys.executable, "-m", "zoo.register", "data.source.frames=5", "data.sequences.test=[3]",
                          f"hydra.run.dir={tmp_path}"], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert res.returncode == 2 and "no two frames of the test sequences are that far apart" in res.stderr
    assert "Traceback" not in res.stderr


def test_the_entry_point_writes_its_outputs(tmp_path):
    res = subprocess.run([sys.executable, "-m", "zoo.register", "data.source.frames=8", "data.sequences.test=[3]",
                          "registration.min_distance=4", "max_pairs=1", "keypoint_radius=2.0",
                          f"hydra.run.dir={tmp_path}"], cwd=REPO, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["register/pairs"] == 1 and 0.0 <= metrics["register/FPFH/recall"] <= 1.0
    assert "| FPFH |" in (tmp_path / "report.md").read_text() and (tmp_path / "results.csv").is_file()
