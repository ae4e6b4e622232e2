"""Object alignment (`zoo.align`): motion estimation, objects from the simulator and from DBSCAN, the CLI."""
import csv
import json
import subprocess
import sys

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from datamodules.errors import DataError
from datamodules.scans.scan import Scan
from datamodules.scans.synthetic.sequence import SyntheticSequence
from tests.conftest import DATA, REPO
from zoo import Descriptor
from zoo.cli.align import align_objects
from zoo.evaluation.objects import ObjectParams, SceneObject, cluster_objects, clusters, instance_objects
from zoo.models.module import DescriptorModule
from zoo.registration.motion import RansacParams, kabsch, motion_errors, ransac, transform


def _motion(angles, translation) -> np.ndarray:
    motion = np.eye(4)
    motion[:3, :3] = Rotation.from_euler("zyx", angles).as_matrix()
    motion[:3, 3] = translation
    return motion


@pytest.fixture(scope="module")
def pair():
    """Two consecutive simulated HDL-64E scans (seed 2000 has a moving car seen in both), the sequence
    and the true motion from the first scan's sensor frame into the second's."""
    seq = SyntheticSequence("hdl64e", seed=2000, frames=2)
    a, b = seq[0], seq[1]
    return seq, a, b, np.linalg.inv(b.pose) @ a.pose


def _majority(ids: np.ndarray) -> tuple[int, float]:
    values, counts = np.unique(ids, return_counts=True)
    return int(values[counts.argmax()]), counts.max() / len(ids)


def test_exact_correspondences_give_the_motion_exactly_raw_and_after_ransac():
    rng = np.random.default_rng(0)
    src = rng.uniform(-5, 5, (200, 3))
    truth = _motion([0.3, -0.1, 0.05], [1.0, -2.0, 0.3])
    dst = transform(truth, src)
    np.testing.assert_allclose(kabsch(src, dst), truth, atol=1e-9)
    motion, inliers = ransac(src, dst, RansacParams())
    np.testing.assert_allclose(motion, truth, atol=1e-9)
    assert inliers.all() and max(motion_errors(motion, truth)) < 1e-7
    wrong = dst.copy()
    wrong[:60] = rng.uniform(-5, 5, (60, 3))  # 30% outliers: RANSAC still exact, least squares not
    motion, inliers = ransac(src, wrong, RansacParams())
    np.testing.assert_allclose(motion, truth, atol=1e-9)
    assert inliers[60:].all() and not inliers[:60].any() and motion_errors(kabsch(src, wrong), truth)[0] > 0.1


def test_open3d_checkers_keep_ransac_exact_among_mostly_wrong_correspondences():
    rng = np.random.default_rng(1)
    src = rng.uniform(-20, 20, (400, 3))
    truth = _motion([0.8, 0.05, -0.02], [9.0, 1.0, 0.1])
    dst = rng.uniform(-20, 20, (400, 3))
    dst[:20] = transform(truth, src[:20])  # 5 % right
    params = RansacParams(threshold=0.3, edge_length=0.9, distance_check=True)
    motion, inliers = ransac(src, dst, params)
    np.testing.assert_allclose(motion, truth, atol=1e-9)
    assert inliers[:20].all() and not inliers[20:].any()
    assert "edge-length check 0.9, distance check" in params.describe()
    # every edge shrinks by 0.8: plain RANSAC fits some motion, the edge-length check refuses every sample
    src = rng.uniform(-5, 5, (400, 3))
    assert np.isfinite(ransac(src, 0.8 * src, RansacParams(threshold=0.3, iterations=2000))[0]).all()
    motion, inliers = ransac(src, 0.8 * src, RansacParams(threshold=0.3, iterations=2000, edge_length=0.9))
    assert np.isnan(motion).all() and not inliers.any()
    with pytest.raises(DataError, match="ransac.edge_length=1.5: the edge-length similarity must lie in"):
        RansacParams(edge_length=1.5)


def test_fewer_than_three_correspondences_are_a_failure_not_a_crash():
    src = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    assert np.isnan(kabsch(src, src)).all() and np.isnan(motion_errors(kabsch(src, src), np.eye(4))).all()
    motion, inliers = ransac(src, src, RansacParams())
    assert np.isnan(motion).all() and inliers.shape == (2,) and not inliers.any()
    points = np.array([[10.0, 0.0, 0.0], [10.0, 1.0, 0.0], [10.0, 0.0, 1.0]] + [[20.0, 5.0, 0.0]] * 2, np.float32)
    scan = Scan(points, np.full(len(points), 0.5, np.float32), np.eye(4), "hdl64e")
    tiny = SceneObject(0, "sign", np.array([3, 4]), np.array([3, 4]))  # one point twice: one keypoint
    ok = SceneObject(1, "wall", np.arange(3), np.arange(3))
    fail, fine = align_objects(Descriptor.handcrafted("fpfh"), scan, scan, [tiny, ok], 0.2, RansacParams())
    assert fail.keypoints == (1, 1) and np.isnan(fail.errors(np.eye(4))).all()
    assert fine.keypoints == (3, 3) and np.isfinite(fine.errors(np.eye(4))[:2]).all()  # raw: three suffice


def test_objects_moved_by_a_known_motion_align_within_5_cm(pair):
    """Each object and its surroundings moved by a motion that maps the sampling grid (leaf 0.25 m) onto
    itself: the keypoints of the moved copy are the moved keypoints, described by the same descriptor."""
    seq, a, _, _ = pair
    objects = instance_objects(a.object_ids, a.object_ids, seq.object_classes, ObjectParams())
    cars = [o for o in objects if o.label == "car" and 10 < np.linalg.norm(a.points[o.a].mean(0)[:2]) < 20]
    centres = np.stack([a.points[o.a].mean(0) for o in cars])
    near = np.flatnonzero(np.linalg.norm(a.points[:, None] - centres, axis=2).min(1) < 6)  # a crop: faster
    crop = Scan(a.points[near], a.intensity[near], np.eye(4), a.sensor)
    truth = _motion([np.pi / 2, 0.0, 0.0], [0.75, -0.5, 0.25])
    moved = Scan(transform(truth, crop.points).astype(np.float32), crop.intensity, np.eye(4), a.sensor)
    local = [SceneObject(o.id, o.label, *[np.flatnonzero(np.isin(near, o.a))] * 2) for o in cars]
    assert len(local) == 2 and all(len(o.a) > 150 for o in local)
    for r in align_objects(Descriptor.handcrafted("fpfh"), crop, moved, local, 0.25, RansacParams()):
        raw_te, raw_re, ransac_te, ransac_re = r.errors(truth)
        assert r.keypoints[0] > 50 and raw_te < 0.05 and ransac_te < 0.05 and max(raw_re, ransac_re) < 0.01


def test_dbscan_objects_agree_with_the_simulators_instances(pair):
    seq, a, _, _ = pair
    labels = clusters(a.points, ObjectParams())
    sizes = np.bincount(labels[labels >= 0])
    gated = np.flatnonzero((sizes >= 150) & (sizes <= 4000))
    purity = np.array([_majority(a.object_ids[labels == k])[1] for k in gated])
    pure = (purity >= 0.9).mean()
    objects = instance_objects(a.object_ids, a.object_ids, seq.object_classes, ObjectParams())
    found = np.mean([_majority(labels[o.a])[0] >= 0 and _majority(labels[o.a])[1] >= 0.8 for o in objects])
    print(f"{len(gated)} clusters of 150-4000 points, {pure:.0%} with >= 90% of their points on one instance; "
          f"{found:.0%} of {len(objects)} static instances with >= 80% of their points in one cluster")
    assert len(gated) >= 10 and pure >= 0.85 and found >= 0.8


def test_a_moving_car_is_not_taken_as_a_static_object(pair):
    seq, a, b, truth = pair
    classes = seq.object_classes
    labels = clusters(a.points, ObjectParams())
    movers = [k for k in np.unique(labels[labels >= 0]) if 150 <= (labels == k).sum() <= 4000
              and classes[_majority(a.object_ids[labels == k])[0]] == "moving_car"]
    assert movers, "the moving car should be a cluster of the size gate, or this test checks nothing"
    objects = cluster_objects(a.points, b.points, truth, ObjectParams())
    kinds = [classes[_majority(a.object_ids[o.a])[0]] for o in objects]
    assert len(objects) >= 10 and "moving_car" not in kinds and not set(movers) & {o.id for o in objects}
    assert "moving_car" not in {o.label for o in instance_objects(a.object_ids, b.object_ids, classes, ObjectParams())}


def _align(*args):
    return subprocess.run([sys.executable, "-m", "zoo.align", *args], cwd=REPO, capture_output=True, text=True,
                          timeout=600)


@pytest.mark.parametrize("override,message", [("gap=0", "gap=0: must be an integer >= 1"),
                                              ("handcrafted=[fpfh,sift]", "handcrafted: unknown ['sift']")])
def test_bad_config_values_give_one_clear_line(override, message, tmp_path):
    res = _align(override, f"hydra.run.dir={tmp_path}")
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr[-2000:]
    last = res.stderr.strip().splitlines()[-1]
    assert last.startswith("error: ") and message in last


def test_a_tiny_run_writes_metrics_report_results_and_figures(tmp_path):
    torch.manual_seed(0)
    module = DescriptorModule({"name": "densenet"}, {"name": "metric"}, data=DATA)
    ckpt = tmp_path / "untrained.ckpt"
    torch.save({"hyper_parameters": dict(module.hparams), "state_dict": module.state_dict()}, ckpt)
    out = tmp_path / "align"
    res = _align(f"ckpts=[{ckpt}]", "handcrafted=[fpfh]", "sensor=hdl32e", "data.sequences.test=[2000]",
                 "data.source.frames=2", "max_objects=3", "plots=2", f"hydra.run.dir={out}")
    assert res.returncode == 0, res.stderr[-3000:]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["align/objects"] == 3
    for name in ("DenseNet+MetricHead", "FPFH"):
        for key in ("raw_te", "raw_re", "ransac_te", "ransac_re"):
            assert np.isfinite(metrics[f"align/{name}/{key}_mean"]) and metrics[f"align/{name}/{key}_std"] >= 0
        assert metrics[f"align/{name}/match_seconds"] > 0
    rows = list(csv.DictReader(open(out / "results.csv")))
    assert len(rows) == 6 and {r["method"] for r in rows} == {"DenseNet+MetricHead", "FPFH"}
    assert all(150 <= int(r["points_a"]) <= 4000 for r in rows)
    report = (out / "report.md").read_text()
    assert "inlier threshold 0.3 m" in report and "| FPFH |" in report and "hdl32e" in report
    assert f"\nCheckpoints: DenseNet+MetricHead `{ckpt}`.\n\n## Each object" in report
    assert [p.name for p in sorted(out.glob("object_*.png"))] == ["object_00.png", "object_01.png"]
    assert all(p.stat().st_size > 20_000 for p in out.glob("object_*.png"))
