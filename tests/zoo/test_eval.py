import csv
import json
import subprocess
import sys

import torch

from tests.conftest import REPO
from tests.zoo.test_train import SHORT, TINY_DATA


def _run(module, *args):
    return subprocess.run([sys.executable, "-m", module, *args], cwd=REPO, capture_output=True, text=True,
                          timeout=900)


def test_eval_on_a_tiny_generated_set_writes_all_its_files(tmp_path):
    cache = f"paths.cache_dir={tmp_path / 'cache'}"
    res = _run("zoo.train", *TINY_DATA, *SHORT, cache, "test=false", f"hydra.run.dir={tmp_path / 'train'}")
    assert res.returncode == 0, res.stderr[-2000:]
    out = tmp_path / "eval"
    res = _run("zoo.eval", *TINY_DATA, cache, f"ckpts=[{tmp_path / 'train'}]", "handcrafted=[fpfh,shot,3dsc]",
               "max_pairs=200", f"hydra.run.dir={out}")
    assert res.returncode == 0, res.stderr[-2000:]
    metrics = json.loads((out / "metrics.json").read_text())
    for name in ("DenseNet+MetricHead", "FPFH", "SHOT", "3DSC"):
        assert 0.0 <= metrics[f"fpr95/{name}"] <= 1.0 and 0.0 <= metrics[f"auc/{name}"] <= 1.0
    rows = list(csv.DictReader(open(out / "results.csv")))
    assert [r["feature_size"] for r in rows] == ["256", "33", "352", "1980"]
    assert (out / "roc.png").stat().st_size > 10_000 and "| SHOT | 352 |" in (out / "report.md").read_text()


def test_missing_or_foreign_checkpoint(tmp_path):
    res = _run("zoo.eval", f"ckpts=[{tmp_path / 'nope.ckpt'}]", f"hydra.run.dir={tmp_path / 'a'}")
    assert res.returncode == 2 and "checkpoint not found" in res.stderr and "Traceback" not in res.stderr
    bad = tmp_path / "bad.ckpt"
    torch.save({"hyper_parameters": {"backbone": {"_target_": "zoo.backbones.resnet8.ResNet8"},
                                     "head": {"_target_": "zoo.heads.metric.MetricHead"}},
                "state_dict": {"backbone.trunk.0.weight": torch.zeros(3)}}, bad)
    res = _run("zoo.eval", f"ckpts=[{bad}]", f"hydra.run.dir={tmp_path / 'b'}")
    assert res.returncode == 2 and "weights do not fit" in res.stderr and "Traceback" not in res.stderr
