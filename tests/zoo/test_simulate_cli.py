import json
import subprocess
import sys

import numpy as np

from datamodules.scans.kitti import KittiSequence
from tests.conftest import REPO


def _run(*args, cwd):
    return subprocess.run([sys.executable, "-m", *args], cwd=cwd, capture_output=True, text=True, timeout=300)


def test_simulate_writes_a_kitti_sequence(tmp_path):
    out = tmp_path / "kitti"
    res = _run("zoo.simulate", f"out={out}", "sensor=hdl32e", "frames=3", "seed=4", "sequence=07",
               f"hydra.run.dir={tmp_path / 'run'}", cwd=REPO)
    assert res.returncode == 0, res.stderr
    seq = KittiSequence(out, 7)
    assert len(seq) == 3 and seq.layout == "odometry"
    assert np.linalg.norm(seq.poses[2][:3, 3]) > 0.5  # the vehicle moved
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["frames"] == 3 and metrics["points_mean"] > 20_000
    assert (tmp_path / "run" / "report.md").is_file()


def test_unknown_sensor_on_the_command_line(tmp_path):
    res = _run("zoo.simulate", f"out={tmp_path}", "sensor=nope", cwd=REPO)
    assert res.returncode != 0
    assert "sensor/nope" in res.stderr and "hdl64e" in res.stderr
    assert "Traceback" not in res.stderr
