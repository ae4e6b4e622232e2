"""`pip install .` (not editable): the wheel carries the configs and runs without the source tree."""
import json
import os
import subprocess
import sys

import pytest

from tests.conftest import REPO, SHORT, TINY_DATA
from zoo.descriptors.pretrained import DEFAULT


@pytest.mark.slow
def test_the_installed_wheel_trains_evaluates_and_describes(tmp_path):
    wheels, target, cwd = tmp_path / "wheels", tmp_path / "site", tmp_path / "elsewhere"
    cwd.mkdir()
    pip = [sys.executable, "-m", "pip", "-q"]
    subprocess.run([*pip, "wheel", str(REPO), "--no-deps", "--no-build-isolation", "-w", str(wheels)], check=True)
    subprocess.run([*pip, "install", "--no-deps", "--target", str(target), *map(str, wheels.glob("*.whl"))],
                   check=True)
    env = {**os.environ, "PYTHONPATH": str(target)}  # the wheel's packages, ahead of the editable checkout

    def run(*args):
        res = subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
        assert res.returncode == 0, res.stderr[-3000:]
        return res.stdout

    assert run("-c", "import zoo, datamodules.configs as c; print(zoo.__file__, c.CONFIG_DIR)").split() == [
        str(target / "zoo" / "__init__.py"), str(target / "zoo" / "conf")]
    cache = f"paths.cache_dir={tmp_path / 'cache'}"
    run("-m", "zoo.train", *TINY_DATA, *SHORT, cache, "hydra.run.dir=train")
    run("-m", "zoo.eval", *TINY_DATA, cache, "ckpts=[train]", "handcrafted=[fpfh]", "max_pairs=100", "hydra.run.dir=eval")
    names = {"fpr95/DenseNet+MetricHead (1.6+4 m cubes)", "fpr95/FPFH"}  # the default model, named with its cubes
    assert set(json.loads((cwd / "eval" / "metrics.json").read_text())) >= names
    out = run("-c", "from zoo import Descriptor; from datamodules.scans.synthetic.sequence import SyntheticSequence;"
              "d = Descriptor.load('train'); print(d.describe(SyntheticSequence('hdl64e', seed=3, frames=1)[0])"
              ".descriptors.shape[1])")
    assert out.strip() == "256"
    out = run("-c", "from zoo import Descriptor; d = Descriptor.pretrained(); print(d.identity, d.size)")
    assert f"@pretrained:{DEFAULT}:" in out  # the shipped weights travel inside the wheel
