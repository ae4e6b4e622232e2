import json
import subprocess
import sys

import numpy as np
import pytest

from datamodules.scans.folder import FolderSequence
from datamodules.scans.io import write_bin
from datamodules.scans.poses import read_poses, relative_to_first, write_poses
from datamodules.scans.rosbag import write_bag
from datamodules.scans.synthetic.sequence import SyntheticSequence
from tests.conftest import REPO

TINY = ["data.source.frames=5", "data.sequences.train=[0]", "data.sequences.val=[1]", "data.sequences.test=[2]",
        "data.pairs.test_pairs=300", "data.pairs.val_pairs=100", "data.keypoints.radius=1.5"]


@pytest.mark.slow
def test_prepare_writes_poses_metrics_report_and_pairs(tmp_path):
    run = tmp_path / "run"
    res = subprocess.run([sys.executable, "-m", "zoo.prepare", *TINY, f"paths.cache_dir={tmp_path / 'cache'}",
                          f"hydra.run.dir={run}"], cwd=REPO, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    metrics = json.loads((run / "metrics.json").read_text())
    for key in ("tracks", "patches", "positives", "negatives", "test_pairs", "extraction_seconds",
                "patches_per_second"):
        assert key in metrics
    assert metrics["patches"] == 5 * metrics["tracks"] > 0 and metrics["test_pairs"] == 300
    assert 0.5 < metrics["test/raw_l2_fpr95"] <= 1.0  # raw patches are near chance
    assert len(read_poses(run / "poses.txt")) == 5
    assert (run / "pairs.png").stat().st_size > 10_000 and "pairs.png" in (run / "report.md").read_text()


@pytest.mark.slow
def test_prepare_on_a_folder_writes_the_poses_of_all_its_frames(tmp_path):
    root, run = tmp_path / "drive", tmp_path / "run"
    root.mkdir()
    seq = SyntheticSequence("hdl32e", seed=3, frames=20)  # spans: train 10 frames, val 5, test 5
    for i, scan in enumerate(seq):
        write_bin(root / f"{i:04d}.bin", scan.points, scan.intensity)
    exact = relative_to_first(seq.poses)
    write_poses(tmp_path / "exact.txt", exact)
    res = subprocess.run([sys.executable, "-m", "zoo.prepare", "data=folder", "sensor=hdl32e", f"data.root={root}",
                          f"data.poses={tmp_path / 'exact.txt'}", "data.keypoints.radius=1.5",
                          "data.pairs.test_pairs=300", "data.pairs.val_pairs=100",
                          f"paths.cache_dir={tmp_path / 'cache'}", f"hydra.run.dir={run}"],
                         cwd=REPO, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    assert len(read_poses(run / "poses.txt")) == 20
    np.testing.assert_allclose(FolderSequence(root, poses=run / "poses.txt").poses, exact, atol=1e-6)


def test_bad_value_on_the_command_line(tmp_path):
    res = subprocess.run([sys.executable, "-m", "zoo.prepare", "data.patch.cube_size=-1",
                          f"paths.cache_dir={tmp_path}", f"hydra.run.dir={tmp_path / 'run'}"],
                         cwd=REPO, capture_output=True, text=True, timeout=300)
    assert res.returncode == 2
    assert res.stderr.strip().splitlines()[-1].startswith("error: data.patch.cube_size=-1")
    assert "Traceback" not in res.stderr


@pytest.mark.slow
def test_prepare_a_mix_reports_each_part_and_eval_refuses_it(tmp_path):
    part = ["source.frames=5", "sequences.train=[]", "sequences.val=[]", "pairs.test_pairs=300",
            "pairs.val_pairs=100", "keypoints.radius=1.5"]
    run = tmp_path / "run"
    mix = ["data=mix", "~data.parts.real", "~data.weights.real", "+data@data.parts.other=synthetic",
           *(f"data.parts.{name}.{o}" for name in ("sim", "other") for o in part),
           "data.parts.sim.sequences.test=[2]", "data.parts.other.sequences.test=[3]", f"paths.cache_dir={tmp_path}"]
    res = subprocess.run([sys.executable, "-m", "zoo.prepare", *mix, f"hydra.run.dir={run}"], cwd=REPO,
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    for name in ("sim", "other"):
        assert json.loads((run / name / "metrics.json").read_text())["test_pairs"] == 300
    assert (run / "sim" / "report.md").read_text() != (run / "other" / "report.md").read_text()
    for entry in ("zoo.eval", "zoo.align", "zoo.register"):
        res = subprocess.run([sys.executable, "-m", entry, *mix, "handcrafted=[fpfh]", f"hydra.run.dir={tmp_path}/e"],
                             cwd=REPO, capture_output=True, text=True, timeout=300)
        assert res.returncode == 2 and "Traceback" not in res.stderr, (entry, res.stderr)
        assert "data=mix mixes several sources and is for training" in res.stderr.strip().splitlines()[-1]


@pytest.mark.slow
def test_prepare_on_a_bag_writes_the_poses_of_all_its_frames(tmp_path):
    run = tmp_path / "run"
    seq = SyntheticSequence("hdl32e", seed=3, frames=20)
    write_bag(tmp_path / "drive", [(s.points, s.intensity) for s in seq], topic="/points", ros=2)  # MCAP
    exact = relative_to_first(seq.poses)
    write_poses(tmp_path / "exact.txt", exact)
    res = subprocess.run([sys.executable, "-m", "zoo.prepare", "data=rosbag", "sensor=hdl32e",
                          f"data.path={tmp_path / 'drive'}", f"data.poses={tmp_path / 'exact.txt'}",
                          "data.keypoints.radius=1.5", "data.pairs.test_pairs=300", "data.pairs.val_pairs=100",
                          f"paths.cache_dir={tmp_path / 'cache'}", f"hydra.run.dir={run}"],
                         cwd=REPO, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    np.testing.assert_allclose(read_poses(run / "poses.txt"), exact, atol=1e-6)
    assert json.loads((run / "metrics.json").read_text())["test_pairs"] == 300
