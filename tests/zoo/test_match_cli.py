"""`python -m zoo.match` on two of a user's files: the transform, matches, report and figures, and one line
when the result cannot be trusted."""
import csv
import json
import subprocess
import sys

import numpy as np
import pytest
from omegaconf import OmegaConf

from datamodules.errors import DataError
from datamodules.params import config_params
from datamodules.scans.inputs import read_scan
from datamodules.scans.io import write_bin
from datamodules.scans.rosbag import write_bag
from datamodules.scans.synthetic.sequence import SyntheticSequence
from tests.conftest import REPO
from zoo.cli.match import against, descriptor, distrust
from zoo.descriptors.base import Matches
from zoo.evaluation.registration import turned
from zoo.registration.motion import RansacParams
from zoo.registration.pair import SCAN_RANSAC, Registration, RegistrationParams


def _match(tmp_path, *args):
    return subprocess.run([sys.executable, "-m", "zoo.match", *args, f"hydra.run.dir={tmp_path / 'run'}"],
                          cwd=REPO, capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def drive(tmp_path_factory):
    """Frames 0 and 4 of a simulated drive (~3 m apart) as .bin files and in a bag, and b's true motion."""
    root = tmp_path_factory.mktemp("drive")
    seq = SyntheticSequence("hdl64e", seed=11, frames=5)
    a, b = seq[0], seq[4]
    write_bin(root / "a.bin", a.points, a.intensity)
    write_bin(root / "b.bin", b.points, b.intensity)
    write_bag(root / "drive.bag", [(s.points, s.intensity) for s in seq], ros=1)
    truth = np.linalg.inv(a.pose) @ b.pose
    np.savetxt(root / "truth.txt", truth)
    return root, truth


def test_two_files_registered_with_fpfh_give_the_true_motion_and_every_output(drive, tmp_path):
    root, truth = drive
    res = _match(tmp_path, f"a={root / 'a.bin'}", f"b={root / 'b.bin'}", "handcrafted=fpfh",
                 f"truth={root / 'truth.txt'}", "keypoints.radius=1.0")
    assert res.returncode == 0, res.stderr[-2000:]
    run = tmp_path / "run"
    np.testing.assert_allclose(np.loadtxt(run / "transform.txt"), truth, atol=0.05)
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["rte_m"] < 0.1 and metrics["inliers"] >= 12 and metrics["fitness"] > 0.5 and metrics["trusted"] == 1
    assert metrics["correct"] == 1 and "**correct**" in (run / "report.md").read_text()
    assert "rotation error" in res.stdout and ": correct (correct is under 2 m and 5 deg)" in res.stdout
    rows = list(csv.DictReader(open(run / "matches.csv")))
    assert len(rows) == metrics["matches"] and sum(int(r["inlier"]) for r in rows) == metrics["inliers"]
    assert "registered" in (run / "report.md").read_text() and "translation error" in (run / "report.md").read_text()
    assert (run / "alignment.png").stat().st_size > 20_000 and (run / "matches.png").stat().st_size > 20_000


def test_frames_of_a_bag_or_a_folder_are_picked_by_index(drive):
    root, _ = drive
    seq = SyntheticSequence("hdl64e", seed=11, frames=5)
    np.testing.assert_array_equal(read_scan(root / "drive.bag", 4, key="b").points, seq[4].points)
    np.testing.assert_array_equal(read_scan(root, 1, key="a").points, read_scan(root / "b.bin").points)  # a.bin, b.bin
    with pytest.raises(DataError, match=r"b_index=9: .*drive\.bag holds 5 frames \(0 to 4\)"):
        read_scan(root / "drive.bag", 9, key="b")


@pytest.mark.slow
def test_the_cli_registers_two_frames_of_a_bag(drive, tmp_path):
    root, truth = drive
    res = _match(tmp_path, f"a={root / 'drive.bag'}", f"b={root / 'drive.bag'}", "a_index=0", "b_index=4",
                 "handcrafted=fpfh", f"truth={root / 'truth.txt'}", "keypoints.radius=1.0")
    assert res.returncode == 0, res.stderr[-2000:]
    assert json.loads((tmp_path / "run" / "metrics.json").read_text())["rte_m"] < 0.1


@pytest.mark.slow
def test_the_default_model_registers_a_scan_turned_by_a_yaw_at_the_right_quarter_turn(drive, tmp_path):
    root, truth = drive
    b = turned(read_scan(root / "b.bin"), np.deg2rad(110.0))  # another heading: its scene frame a quarter turn off
    write_bin(tmp_path / "b.bin", b.points, b.intensity)
    np.savetxt(tmp_path / "truth.txt", truth @ b.pose)  # read_scan's pose is the identity, turned's its turn back
    res = _match(tmp_path, f"a={root / 'a.bin'}", f"b={tmp_path / 'b.bin'}", f"truth={tmp_path / 'truth.txt'}")
    assert res.returncode == 0, res.stderr[-2000:]
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["correct"] == 1 and metrics["rte_m"] < 0.1 and metrics["turn"] == 1


def test_too_few_inliers_or_a_low_fitness_is_not_trusted():
    cfg = OmegaConf.create({"min_inliers": 12, "min_fitness": 0.3, "registration": {"icp_distance": 1.0}})
    keys = np.zeros((20, 3))
    matches = Matches(np.arange(20), np.arange(20), np.ones(20))

    def result(inliers: int, fitness: float, transform=np.eye(4)) -> Registration:
        return Registration(transform, transform, keys, keys, matches, np.arange(20) < inliers, fitness, 0.1, {})

    assert distrust(result(12, 0.3), cfg) is None
    assert distrust(result(11, 0.9), cfg) == "11 RANSAC inliers of 20 matches, fewer than min_inliers=12"
    assert distrust(result(20, 0.2), cfg).startswith("fitness 0.200 (share of b's points within 1.0 m of a's)")
    assert distrust(result(0, float("nan"), np.full((4, 4), np.nan)), cfg) == "RANSAC found no motion among 20 matches"


def test_a_result_off_the_truth_is_reported_wrong_even_when_trusted():
    params = RegistrationParams()
    assert params.correct(1.9, 4.9) and not params.correct(9.45, 0.7) and not params.correct(0.1, 5.0)
    assert against((9.45, 0.7), "truth.txt", params) == (
        "against truth.txt: translation error 945.0 cm, rotation error 0.700 deg: "
        "**wrong** (correct is under 2 m and 5 deg)")


@pytest.mark.slow
def test_an_untrustworthy_registration_exits_1_with_one_line_and_still_reports(drive, tmp_path):
    root, _ = drive
    other = SyntheticSequence("hdl64e", seed=99, frames=1)[0]  # another street: nothing to match
    write_bin(tmp_path / "other.bin", other.points, other.intensity)
    res = _match(tmp_path, f"a={root / 'a.bin'}", f"b={tmp_path / 'other.bin'}", "handcrafted=fpfh",
                 "keypoints.radius=2.0", "min_inliers=1000")
    assert res.returncode == 1 and "Traceback" not in res.stderr
    assert res.stderr.strip().splitlines()[-1].startswith("error: registration not trusted: ")
    assert "not trusted" in (tmp_path / "run" / "report.md").read_text()


def test_two_descriptors_at_once_and_a_missing_file_are_one_line_each():
    cfg = OmegaConf.create({"model": None, "ckpt": "run", "handcrafted": "fpfh", "keypoints": {"radius": None}})
    with pytest.raises(DataError, match="ckpt and handcrafted: give one of model=NAME, ckpt=RUN and handcrafted=NAME"):
        descriptor(cfg)
    with pytest.raises(DataError, match=r"x\.bin: no such file \(a\)"):
        read_scan("x.bin", key="a")
    cfg = OmegaConf.create({"model": None, "ckpt": None, "handcrafted": None, "keypoints": {},
                            "inference": {"workers": None, "worker": 1}})  # as +inference.worker=1 gives
    with pytest.raises(DataError, match=r"^inference\.worker: not an inference option; choose from "
                                        r"inference\.precision, inference\.batch, inference\.workers"):
        descriptor(cfg)


def test_the_api_registers_as_the_cli_is_configured():
    cfg = OmegaConf.load(REPO / "conf" / "match.yaml")
    assert config_params(RansacParams, cfg.ransac, "ransac") == SCAN_RANSAC
