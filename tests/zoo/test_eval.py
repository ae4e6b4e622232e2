import csv
import json
import subprocess
import sys
from types import SimpleNamespace

import pytest
import torch

from datamodules.errors import DataError
from datamodules.patches import PatchParams
from tests.conftest import REPO, SHORT, TINY_DATA
from zoo.evaluation.data import check_patch
from zoo.evaluation.methods import checkpoint_files, method_name

MODEL = "DenseNet+MetricHead (1.6+4 m cubes)"  # the default model, named with its patch's cubes


def _run(module, *args):
    return subprocess.run([sys.executable, "-m", module, *args], cwd=REPO, capture_output=True, text=True,
                          timeout=900)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """(cache override, run directory) of a briefly trained default model."""
    root = tmp_path_factory.mktemp("trained")
    cache = f"paths.cache_dir={root / 'cache'}"
    res = _run("zoo.train", *TINY_DATA, *SHORT, cache, "test=false", f"hydra.run.dir={root / 'train'}")
    assert res.returncode == 0, res.stderr[-2000:]
    return cache, root / "train"


def test_method_names_tell_channels_patch_frame_and_cube_apart():
    both, view = ("depth", "intensity"), PatchParams()
    assert method_name(SimpleNamespace(name="DenseNet+MetricHead", channels=both, patch=view)) == "DenseNet+MetricHead"
    assert method_name(SimpleNamespace(name="ResNet8+Hinge", channels=("depth",), patch=PatchParams(frame="sensor"))
                       ) == "ResNet8+Hinge (depth only, sensor frame)"
    assert method_name(SimpleNamespace(name="DenseNet+MetricHead", channels=both, patch=PatchParams(cube_size=2.4))
                       ) == "DenseNet+MetricHead (2.4 m cube)"
    assert method_name(SimpleNamespace(name="DenseNet+MetricHead", channels=both, patch=PatchParams(scales=(1, 1.5)))
                       ) == "DenseNet+MetricHead (1.6+2.4 m cubes)"


def test_other_scales_are_evaluated_on_the_same_pairs_unless_cached_patches_are_fed():
    two, one = SimpleNamespace(patch=PatchParams(scales=(1.0, 1.5))), SimpleNamespace(patch=PatchParams())
    check_patch(two, one, "run.ckpt")  # the checkpoint cuts its own patches at the data's keypoints
    with pytest.raises(DataError, match=r"data\.patch\.scales=\[1\], but run\.ckpt .*scales=\[1,1\.5\]$"):
        check_patch(two, one, "run.ckpt", cached=True)
    with pytest.raises(DataError, match=r"data\.patch\.cube_size=1\.6, but run\.ckpt"):
        check_patch(SimpleNamespace(patch=PatchParams(cube_size=2.4)), one, "run.ckpt")


def test_checkpoints_come_from_files_runs_their_checkpoints_folders_and_multiruns(tmp_path):
    best = [tmp_path / "multi" / run / "checkpoints" / "best.ckpt" for run in ("0", "1")]
    for path in best:
        path.parent.mkdir(parents=True)
        path.touch()
    run = best[0].parent.parent
    entries = [best[0], run, run / "checkpoints", tmp_path / "multi"]
    assert checkpoint_files([str(e) for e in entries]) == [best[0]] * 3 + best
    (tmp_path / "empty").mkdir()
    with pytest.raises(DataError, match="no checkpoints/best.ckpt below this directory"):
        checkpoint_files([str(tmp_path / "empty")])


@pytest.mark.slow
def test_a_nested_list_of_checkpoints_is_evaluated_as_one_ensemble(trained, tmp_path):
    cache, run = trained
    out = tmp_path / "eval"
    res = _run("zoo.eval", *TINY_DATA, cache, f"ckpts=[{run},[{run},{run}]]", "handcrafted=[]", "max_pairs=200",
               f"hydra.run.dir={out}")
    assert res.returncode == 0, res.stderr[-2000:]
    metrics = json.loads((out / "metrics.json").read_text())
    single, ensemble = MODEL, f"Ensemble[{MODEL}, {MODEL}]"
    # twice the same model: every score doubled, the same ranking
    assert metrics[f"fpr95/{ensemble}"] == metrics[f"fpr95/{single}"]
    assert metrics[f"auc/{ensemble}"] == pytest.approx(metrics[f"auc/{single}"], abs=1e-6)
    assert [r["feature_size"] for r in csv.DictReader(open(out / "results.csv"))] == ["256", "512"]
    ckpt = run / "checkpoints" / "best.ckpt"
    assert f"{ensemble} `{ckpt}`, `{ckpt}`." in (out / "report.md").read_text()
    res = _run("zoo.eval", *TINY_DATA, cache, f"ckpts=[[{run}]]", "handcrafted=[]", f"hydra.run.dir={tmp_path / 'b'}")
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert "holds 1 checkpoint; an ensemble needs two or more" in res.stderr


# SHOT and 3DSC go the same way as FPFH and have their own tests (test_handcrafted.py); all three: slow.
@pytest.mark.parametrize("handcrafted", [pytest.param(["FPFH"], id="fpfh"),
                                         pytest.param(["FPFH", "SHOT", "3DSC"], id="all", marks=pytest.mark.slow)])
def test_eval_on_a_tiny_generated_set_writes_all_its_files(handcrafted, trained, tmp_path):
    cache, run = trained
    out = tmp_path / "eval"
    res = _run("zoo.eval", *TINY_DATA, cache, f"ckpts=[{run}]",
               f"handcrafted=[{','.join(handcrafted).lower()}]", "max_pairs=200", f"hydra.run.dir={out}")
    assert res.returncode == 0, res.stderr[-2000:]
    metrics = json.loads((out / "metrics.json").read_text())
    for name in (MODEL, *handcrafted):
        assert 0.0 <= metrics[f"fpr95/{name}"] <= 1.0 and 0.0 <= metrics[f"auc/{name}"] <= 1.0
        # the overall rate is a weighted mean of the rates on horizontal-surface pairs and on the rest
        flat, other = metrics[f"fpr95_horizontal/{name}"], metrics[f"fpr95_other/{name}"]
        assert min(flat, other) - 1e-9 <= metrics[f"fpr95/{name}"] <= max(flat, other) + 1e-9
    rows = list(csv.DictReader(open(out / "results.csv")))
    sizes = {"FPFH": "33", "SHOT": "352", "3DSC": "1980"}
    assert [r["feature_size"] for r in rows] == ["256", *(sizes[h] for h in handcrafted)]
    report = (out / "report.md").read_text()
    assert (out / "roc.png").stat().st_size > 10_000 and "| FPFH | 33 |" in report
    assert "both lie on a horizontal surface (|normal . z| > 0.9, normals within 0.5 m;" in report
    assert float(rows[-1]["fpr95_horizontal_percent"]) == pytest.approx(100 * flat)  # the last method's
    assert f"\nCheckpoints: {MODEL} `{run / 'checkpoints' / 'best.ckpt'}`.\n" in report


def test_a_missing_checkpoint_is_one_line(tmp_path):
    res = _run("zoo.eval", f"ckpts=[{tmp_path / 'nope.ckpt'}]", f"hydra.run.dir={tmp_path / 'a'}")
    assert res.returncode == 2 and "checkpoint not found" in res.stderr and "Traceback" not in res.stderr


@pytest.mark.slow  # the refusal itself: test_api.py, in-process
def test_a_foreign_checkpoint_is_one_line(tmp_path):
    bad = tmp_path / "bad.ckpt"
    torch.save({"hyper_parameters": {"backbone": {"_target_": "zoo.models.backbones.resnet8.ResNet8"},
                                     "head": {"_target_": "zoo.models.heads.metric.MetricHead"}},
                "state_dict": {"backbone.trunk.0.weight": torch.zeros(3)}}, bad)
    res = _run("zoo.eval", f"ckpts=[{bad}]", f"hydra.run.dir={tmp_path / 'b'}")
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert "its backbone is named by import path" in res.stderr and "lidar-descriptor-zoo 0.1.0" in res.stderr


@pytest.mark.slow
def test_eval_refuses_other_patches_and_names_frames_the_model_trained_on(trained, tmp_path):
    cache, run = trained
    res = _run("zoo.eval", *TINY_DATA, cache, f"ckpts=[{run}]", "data.patch.cube_size=3.2",
               "handcrafted=[]", f"hydra.run.dir={tmp_path / 'a'}")
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert "data.patch.cube_size=3.2, but" in res.stderr and "was trained with cube_size=1.6" in res.stderr
    res = _run("zoo.eval", *TINY_DATA, cache, f"ckpts=[{run}]", "data.sequences.test=[0]",
               "handcrafted=[]", "max_pairs=100", f"hydra.run.dir={tmp_path / 'b'}")
    assert res.returncode == 0, res.stderr[-2000:]
    assert "was trained on frames this evaluation scores: 0 span [0, 1]" in res.stderr
