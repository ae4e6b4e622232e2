import json
import subprocess
import sys

import pytest

from tests.conftest import REPO
from zoo.benchmarks.inference import flops_per_patch
from zoo.models.checkpoints import default_data_info
from zoo.models.module import DescriptorModule


def bench(tmp_path, *overrides):
    return subprocess.run([sys.executable, "-m", "zoo.bench", *overrides, f"hydra.run.dir={tmp_path}"], cwd=REPO,
                          capture_output=True, text=True, timeout=600)


@pytest.mark.slow
def test_tables_suite_writes_the_papers_tables_and_marks_extrapolated_cells(tmp_path):
    res = bench(tmp_path, "suites=[tables]", "tables.radii=[0.4,0.8]", "tables.radius=0.8",
                "tables.samplings=[3.2,1.6]",
                "tables.sampling=1.6", "tables.backbones=[densenet]", "tables.heads=[metric,hinge]",
                "tables.handcrafted=[fpfh]", "tables.match_size=50", "tables.pilot=16", "tables.cap_s=0.2")
    assert res.returncode == 0, res.stderr[-3000:]
    report = (tmp_path / "report.md").read_text()
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert "Table IV" in report and "Table V" in report and "Matching" in report
    assert (tmp_path / "tables.png").stat().st_size > 10_000
    for name in ("DenseNet+MetricHead", "DenseNet+HingeHead", "FPFH"):
        assert metrics[f"tables/iv/{name}/r0.8/ms_per_feature"] > 0
        assert metrics[f"tables/v/{name}/s1.6/seconds"] > 0
        assert metrics[f"tables/match/{name}/square_s"] > 0
    assert metrics["tables/v/keypoints/s1.6"] > metrics["tables/v/keypoints/s3.2"] > 0
    assert metrics["tables/whole_scan/DenseNet+MetricHead_s"] > metrics["tables/v/DenseNet+MetricHead/s1.6/seconds"]
    # the metric head's all-pairs matching of a scan's keypoints is far past a 0.2 s cap: extrapolated
    matching = [line for line in report.splitlines() if line.startswith("| DenseNet+MetricHead |")][-1]
    assert matching.split("|")[2].strip().endswith("*")


@pytest.mark.slow
def test_inference_suite_reports_each_lever(tmp_path):
    res = bench(tmp_path, "suites=[inference]", "inference.backbones=[resnet8,{name: densenet, stem_stride: 2}]",
                "inference.heads=[hinge]", "inference.patches=128", "inference.compile=false", "inference.repeats=1")
    assert res.returncode == 0, res.stderr[-3000:]
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["inference/ResNet8+HingeHead/flops_per_patch"] > 1e6
    strided = DescriptorModule({"name": "densenet", "stem_stride": 2}, {"name": "hinge"}, data=default_data_info())
    assert metrics["inference/DenseNet+HingeHead (stem_stride=2)/flops_per_patch"] == flops_per_patch(strided)
    assert metrics["inference/ResNet8+HingeHead/share_of_peak"] > 0  # a measured ratio: no upper bound under load
    assert "+ BatchNorm folded" in (tmp_path / "report.md").read_text()


@pytest.mark.slow
def test_matching_suite_compares_candidates_with_exact_matching(tmp_path):
    res = bench(tmp_path, "suites=[matching]", "matching.scans=[]", "matching.keypoints=600",
                "matching.exact_size=200", "matching.candidates=[4,200]", "matching.repeats=1")
    assert res.returncode == 0, res.stderr[-3000:]
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["matching/exact_subset_matches"] > 20
    assert metrics["matching/candidates200/recovered"] == 1.0  # every pair a candidate: the exact matches
    assert 0 < metrics["matching/candidates4/recovered"] <= 1.0 and metrics["matching/euclidean_s"] > 0
    assert "| matcher | keypoints | seconds |" in (tmp_path / "report.md").read_text()


def test_models_suite_times_training_in_the_defaults_batches(tmp_path):
    res = bench(tmp_path, "suites=[models]", "models.backbones=[resnet8]", "models.heads=[metric]",
                "models.batch_size=4", "models.steps=1", "models.embed_batch=8")
    assert res.returncode == 0, res.stderr[-3000:]
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    for key in ("train_pairs_per_s", "train_pairs_per_s_mining_all", "train_pairs_per_s_no_mining"):
        assert metrics[f"models/ResNet8+MetricHead/{key}"] > 0
    report = (tmp_path / "report.md").read_text()
    assert "training batch 4 positive pairs and as many in-batch negatives" in report
    assert report.count("| ResNet8+MetricHead |") == 1


def test_an_unknown_suite_is_one_clear_line(tmp_path):
    res = bench(tmp_path, "suites=[tables,speed]")
    assert res.returncode != 0
    assert "suites: unknown ['speed']; choose from" in res.stderr
    assert "Traceback" not in res.stderr
