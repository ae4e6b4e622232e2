"""The public `Descriptor` interface: load, describe, score and match, learned and handcrafted alike."""
import shutil
import warnings
from dataclasses import replace

import numpy as np
import open3d as o3d
import pytest
import torch

import datamodules.patches as patches_module
from datamodules.errors import DataError
from datamodules.frames import surface_normals
from datamodules.keypoints import KeypointParams, select_keypoints
from datamodules.patches import PatchExtractor, PatchParams, decode
from datamodules.scans.synthetic.sequence import SyntheticSequence
from tests.conftest import DATA, SHORT, compose_train, untrained
from zoo import Descriptor, Features, Matches
from zoo.cli.train import train
from zoo.descriptors.learned import LearnedDescriptor
from zoo.descriptors.matching import candidate_matches, euclidean, top_k_matches
from zoo.models.module import DescriptorModule


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A briefly trained default model (DenseNet + metric) and its run directory."""
    out = tmp_path_factory.mktemp("run")
    train(compose_train(tmp_path_factory.mktemp("cache"), out, *SHORT, "test=false"))
    return out


@pytest.fixture(scope="module")
def scans():
    seq = SyntheticSequence("hdl64e", seed=7, frames=2)
    return seq[0], seq[1]


def test_load_describes_a_scan_reproducibly_with_the_recorded_definition(run, scans):
    d = Descriptor.load(run)  # a run directory: its checkpoints/best.ckpt
    assert d.name == "DenseNet+MetricHead" and d.size == 256 and d.patch == PatchParams(scales=(1.0, 2.5))  # default
    assert d.keypoint_params == KeypointParams(radius=1.5, min_points=100)  # the TINY data config's sampling
    a, b = d.describe(scans[0]), d.describe(scans[0])
    assert isinstance(a, Features) and a.descriptors.shape == (len(a), 256) and len(a) > 50
    np.testing.assert_array_equal(a.descriptors, b.descriptors)
    assert Descriptor.load(run / "checkpoints" / "best.ckpt").identity == d.identity
    assert Descriptor.load(run / "checkpoints").identity == d.identity  # the run's checkpoints/ folder


def test_sampled_keypoints_are_the_data_pipelines(run, scans):
    d = Descriptor.load(run)
    scan = scans[0]
    expected = select_keypoints(scan.points, PatchExtractor(scan.points, scan.intensity, d.patch), d.keypoint_params)
    np.testing.assert_array_equal(d.describe(scan).keypoints, scan.points[expected].astype(np.float64))


@pytest.fixture
def normal_estimates(monkeypatch) -> list:
    """The calls to `surface_normals` made by patch extractors during the test."""
    calls = []

    def counted(*args):
        calls.append(args)
        return surface_normals(*args)

    monkeypatch.setattr(patches_module, "surface_normals", counted)
    return calls


def test_sampling_and_patches_share_one_estimate_of_the_surface_normals(scans, normal_estimates):
    d = untrained("resnet8", "hinge", frame="surface")
    scan = scans[0]
    calls = normal_estimates
    sampled = d.describe(scan)
    assert len(calls) == 1 and len(sampled) > 50
    explicit = d.describe(scan, d.sample(scan.points, scan.intensity))
    np.testing.assert_array_equal(sampled.keypoints, explicit.keypoints)
    np.testing.assert_array_equal(sampled.descriptors, explicit.descriptors)
    d.keypoint_params = replace(d.keypoint_params, radius=1.2)  # voxel edges that float32 and float64 split apart
    expected = select_keypoints(scan.points, PatchExtractor(scan.points, scan.intensity, d.patch), d.keypoint_params)
    np.testing.assert_array_equal(d.describe(scan).keypoints, scan.points[expected].astype(np.float64))


@pytest.mark.parametrize("backbone,scales", [("resnet8", [1.0]), ("resnet8", [1.0, 1.5]), ("towers", [1.0, 1.5])])
def test_describe_equals_the_training_modules_embedding_of_the_same_patches(scans, backbone, scales):
    d = untrained(backbone, "metric", scales=scales)
    scan = scans[0]
    keys = scan.points[::2000].astype(np.float64)
    codes = PatchExtractor(scan.points, scan.intensity, PatchParams(scales=tuple(scales))).patches(keys)[0]
    assert codes.shape[1] == 2 * len(scales) and d.patch.scales == tuple(scales)
    with torch.no_grad():
        expected = d.module.embed(torch.from_numpy(decode(codes))).numpy()
    np.testing.assert_allclose(d.describe(scan, keys).descriptors, expected, atol=1e-5)


def test_a_scan_too_sparse_for_any_keypoint_says_so():
    d = untrained("resnet8", "hinge")
    points = np.random.default_rng(0).uniform(-20, 20, (300, 3)).astype(np.float32)
    with pytest.warns(UserWarning, match="no keypoint of this 300-point scan has min_points=100 points in its 1.6 m"):
        assert len(d.describe((points, np.zeros(300, np.float32)))) == 0


def test_inputs_as_arrays_and_open3d_clouds_give_the_same_descriptors(scans):
    d = untrained("resnet8", "hinge")
    scan = scans[0]
    keys = scan.points[::3000]
    ref = d.describe(scan, keys).descriptors
    np.testing.assert_array_equal(d.describe((scan.points, scan.intensity), keys).descriptors, ref)
    cloud = o3d.t.geometry.PointCloud(o3d.core.Tensor(scan.points))
    cloud.point.intensity = o3d.core.Tensor(scan.intensity[:, None])
    np.testing.assert_array_equal(d.describe(cloud, keys).descriptors, ref)
    bare = o3d.t.geometry.PointCloud(o3d.core.Tensor(scan.points))
    with pytest.warns(UserWarning, match="no 'intensity' attribute; using 0"):
        assert d.describe(bare, keys).descriptors.shape == ref.shape


def test_factorised_metric_scores_equal_the_naive_head_call():
    d = untrained("densenet", "metric")
    torch.manual_seed(1)
    a, b = torch.randn(37, 256), torch.randn(23, 256)
    with torch.no_grad():
        fast = d.module.head.pairwise(a, b)
        naive = d.module.head.score(a.repeat_interleave(len(b), 0), b.repeat(len(a), 1)).view(len(a), len(b))
    torch.testing.assert_close(fast, naive, atol=1e-4, rtol=0)
    fa, fb = Features(np.zeros((37, 3)), a.numpy(), d.identity), Features(np.zeros((23, 3)), b.numpy(), d.identity)
    m = d.match(fa, fb, mutual=False, exact=True)
    np.testing.assert_array_equal(m.b, naive.argmax(1).numpy())
    np.testing.assert_allclose(m.scores, naive.max(1).values.numpy(), atol=1e-4)
    d.candidates = 23  # every pair a candidate: the metric's own matches, through the factorised pair scores
    for mutual in (False, True):
        fast, exact = d.match(fa, fb, mutual=mutual), d.match(fa, fb, mutual=mutual, exact=True)
        np.testing.assert_array_equal(np.c_[fast.a, fast.b], np.c_[exact.a, exact.b])
        np.testing.assert_allclose(fast.scores, exact.scores, atol=1e-4)


@pytest.mark.parametrize("top_k", [1, 2])
def test_candidate_matching_equals_exact_matching_when_the_candidates_hold_the_best(top_k):
    # Scores are minus the Euclidean distance in 16 dimensions: the candidate search (on the same distances)
    # always holds each row's best, so the candidates' matches are the exact ones.
    torch.manual_seed(2)
    a, b = torch.randn(300, 16), torch.randn(200, 16)

    def pair_scores(x, y, ix, iy):
        return -(x[ix] - y[iy]).norm(dim=1)

    fast = candidate_matches(pair_scores, a, b, candidates=3, top_k=top_k, mutual=True)
    exact = top_k_matches(euclidean, a, b, top_k=top_k, mutual=True)
    assert len(exact[0]) > 50
    assert set(zip(fast[0].tolist(), fast[1].tolist())) == set(zip(exact[0].tolist(), exact[1].tolist()))
    torch.testing.assert_close(fast[2], -(a[fast[0]] - b[fast[1]]).norm(dim=1))


@pytest.mark.parametrize("top_k", [1, 3])
def test_streaming_top_k_equals_the_dense_computation(top_k):
    scores = torch.randn(70, 45)
    ia, ib, s = top_k_matches(lambda x, y: scores[x.long()][:, y.long()], torch.arange(70), torch.arange(45),
                              top_k=top_k, mutual=True, block=16)
    rows, cols = scores.topk(top_k, 1).indices, scores.topk(top_k, 0).indices
    expected = {(i, int(j)) for i in range(70) for j in rows[i] if i in cols[:, j]}
    assert set(zip(ia.tolist(), ib.tolist())) == expected
    torch.testing.assert_close(s, scores[ia, ib])


def test_a_set_matched_with_itself_gives_the_identity(scans):
    scan = scans[0]
    keys = scan.points[::1500].astype(np.float64)
    for d in (untrained("densenet", "hinge"), Descriptor.handcrafted("shot", radius=1.6)):
        f = d.describe(scan, keys)
        distinct = np.unique(f.descriptors, axis=0, return_index=True)[1]  # equal descriptors tie
        f = Features(f.keypoints[distinct], f.descriptors[distinct], f.method)
        m = d.match(f, f)
        assert len(f) > 30 and isinstance(m, Matches), d
        np.testing.assert_array_equal(m.a, np.arange(len(f)))
        np.testing.assert_array_equal(m.b, np.arange(len(f)))


def test_score_of_aligned_rows(scans):
    d = Descriptor.handcrafted("fpfh", radius=1.6)
    f = d.describe(scans[0], scans[0].points[::5000])
    s = d.score(f.descriptors, f.descriptors[::-1])
    np.testing.assert_allclose(s, -np.linalg.norm(f.descriptors - f.descriptors[::-1], axis=1), rtol=1e-5)


def test_bad_input_gives_one_clear_message(scans):
    d = Descriptor.handcrafted("fpfh")
    with pytest.raises(DataError, match="no finite point"):
        d.describe((np.full((10, 3), np.nan), np.zeros(10)))
    with pytest.raises(DataError, match=r"keypoints must be \(K, 3\) positions.*shape \(4, 2\)"):
        d.describe(scans[0], np.zeros((4, 2)))
    with pytest.raises(DataError, match=r"points must be \(N, 3\)"):
        d.describe((np.zeros((10, 4)), np.zeros(10)))
    other = Descriptor.handcrafted("shot").describe(scans[0], scans[0].points[:3])
    with pytest.raises(DataError, match=r"features from 'SHOT\(radius=1.6\)', but this descriptor is 'FPFH"):
        d.match(other, other)
    with pytest.raises(DataError, match="handcrafted: unknown handcrafted 'sift'; choose from 3dsc, fpfh, shot"):
        Descriptor.handcrafted("sift")
    for make in (lambda **kw: Descriptor.handcrafted("fpfh", **kw),
                 lambda **kw: LearnedDescriptor(untrained("densenet", "metric").module, "untrained", **kw)):
        with pytest.raises(DataError, match="keypoints.bogus: unknown key; choose from radius, min_points"):
            make(keypoints={"bogus": 1})
        with pytest.raises(DataError, match="keypoints.min_points: Value 'many'"):
            make(keypoints={"min_points": "many"})
    with pytest.raises(DataError, match=r"keypoints=0.5: give a mapping of fields to override"):
        LearnedDescriptor(untrained("densenet", "metric").module, "untrained", keypoints=0.5)


def test_empty_keypoint_sets_give_empty_features_and_matches(scans):
    for d in (Descriptor.handcrafted("fpfh"), untrained("densenet", "metric")):
        empty = d.describe(scans[0], np.zeros((0, 3)))
        assert len(empty) == 0 and empty.descriptors.shape == (0, d.size)
        full = d.describe(scans[1], scans[1].points[:5])
        for a, b in ((empty, full), (full, empty), (empty, empty)):
            m = d.match(a, b)
            assert len(m) == 0 and m.a.shape == m.b.shape == m.scores.shape == (0,)


def _resave(run, tmp_path, edit) -> str:
    ckpt = torch.load(run / "checkpoints" / "best.ckpt", weights_only=True)
    edit(ckpt["hyper_parameters"])
    path = tmp_path / "edited.ckpt"
    torch.save(ckpt, path)
    return str(path)


@pytest.mark.parametrize("key,target", [("backbone", "zoo.models.module.np.save"), ("head", "numpy.save"),
                                        ("backbone", "zoo.models.backbones.densenet.torch.save")])
def test_crafted_targets_in_a_checkpoint_are_refused(run, tmp_path, key, target):
    def craft(hp):
        hp[key] = {"_target_": target, "file": str(tmp_path / "written.npy"), "arr": [1]}

    with pytest.raises(DataError, match=f"its {key} is named by import path \\('{target}'\\).*0.1.0"):
        Descriptor.load(_resave(run, tmp_path, craft))
    assert not (tmp_path / "written.npy").exists()


def test_checkpoints_of_an_older_layout_are_refused_naming_the_version_that_reads_them(run, tmp_path):
    def no_data(hp):
        del hp["data"]

    with pytest.raises(DataError, match=r"edited.ckpt: it records no data description .* load it with "
                                        r"lidar-descriptor-zoo 0.1.0 or retrain it"):
        Descriptor.load(_resave(run, tmp_path, no_data))


def test_a_hinge_checkpoint_that_keeps_the_unused_last_conv_is_refused(tmp_path):
    module = DescriptorModule({"name": "resnet8"}, {"name": "hinge"}, data=DATA)
    state = {**module.state_dict(), "backbone.last.weight": torch.zeros(1)}
    torch.save({"hyper_parameters": dict(module.hparams), "state_dict": state}, tmp_path / "hinge.ckpt")
    with pytest.raises(DataError, match="hinge.ckpt: a hinge checkpoint that keeps the unused last conv"):
        Descriptor.load(tmp_path / "hinge.ckpt")


def test_weights_that_do_not_fit_the_model_are_named(run, tmp_path):
    ckpt = torch.load(run / "checkpoints" / "best.ckpt", weights_only=True)
    state = ckpt["state_dict"]
    del state["backbone.last.weight"], state["backbone.last.bias"]  # missing, as an old MatchNet's BatchNorm
    state["head.classifier.0.weight"] = state["head.classifier.0.weight"][:, :100]
    state["backbone.extra.weight"] = torch.zeros(1)
    torch.save(ckpt, tmp_path / "changed.ckpt")
    with pytest.raises(DataError, match=r"changed.ckpt: weights do not fit .*\(DenseNet\+MetricHead\): "
                       r"missing backbone.last.bias, backbone.last.weight; not in the model backbone.extra.weight; "
                       r"other shapes head.classifier.0.weight \(1024, 100\) \(model: \(1024, 512\)\)\. "
                       r".*retrain it"):
        Descriptor.load(tmp_path / "changed.ckpt")


def test_multirun_directories_need_exactly_one_run(run, tmp_path):
    shutil.copytree(run / "checkpoints", tmp_path / "0" / "checkpoints")
    assert Descriptor.load(tmp_path).name == "DenseNet+MetricHead"
    shutil.copytree(run / "checkpoints", tmp_path / "1" / "checkpoints")
    with pytest.raises(DataError, match="2 runs below this directory"):
        Descriptor.load(tmp_path)


def test_match_scores_are_the_scores_of_the_matched_rows(run, scans):
    d = Descriptor.load(run)
    fa, fb = d.describe(scans[0]), d.describe(scans[1])
    m = d.match(fa, fb, mutual=False)
    assert len(m) == len(fa)
    # match runs in the descriptor's precision (bf16 here where the CPU has it), score in fp32
    np.testing.assert_allclose(m.scores, d.score(fa.descriptors[m.a], fb.descriptors[m.b]), atol=0.1 * np.abs(m.scores).max())
    with pytest.raises(DataError, match="keypoints.radiu: unknown key"):
        Descriptor.load(run, keypoints={"radiu": 0.5})
    assert len(Descriptor.load(run, keypoints={"radius": 0.75}).describe(scans[0])) > len(fa)


def test_a_list_of_checkpoints_loads_an_ensemble(run, scans):
    d = Descriptor.load(run)
    e = Descriptor.load([run, run / "checkpoints" / "best.ckpt"])
    assert e.size == 2 * d.size and e.identity == f"ensemble[{d.identity}, {d.identity}]"
    fa, fb = e.describe(scans[0]), d.describe(scans[0])
    np.testing.assert_array_equal(fa.keypoints, fb.keypoints)
    rows = np.roll(np.arange(len(fa)), 3)
    np.testing.assert_allclose(e.score(fa.descriptors, fa.descriptors[rows]),
                               2 * d.score(fb.descriptors, fb.descriptors[rows]), rtol=1e-5, atol=1e-4)


def test_keypoints_far_from_every_scan_point_are_warned_about(scans):
    d = untrained("resnet8", "hinge")
    scan = scans[0]
    keys = np.r_[scan.points[:1], scan.points[:3] + 500.0]  # three in another frame than the scan's
    with pytest.warns(UserWarning, match=r"describe: 3 of 4 keypoints lie more than 1.6 m outside the scan's extent"):
        d.describe(scan, keys)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        d.describe(scan, scan.points[:4])


def test_describe_turns_gives_describe_at_each_turn_from_one_estimate_of_the_normals(scans, normal_estimates):
    d = untrained("resnet8", "hinge", frame="scene")
    scan = scans[0]
    turned = d.describe_turns(scan, turns=[0, 1, -1, 3])
    assert len(normal_estimates) == 1
    np.testing.assert_array_equal(turned[2].descriptors, turned[3].descriptors)  # -1 and 3 quarter turns alike
    for turns, f in ((0, turned[0]), (1, turned[1])):
        np.testing.assert_array_equal(d.describe(scan, turns=turns).descriptors, f.descriptors)
    assert not np.allclose(turned[0].descriptors, turned[1].descriptors)
    fpfh = Descriptor.handcrafted("fpfh", radius=1.6)
    keys = turned[0].keypoints[:20]
    a, b = fpfh.describe_turns(scan, keys, turns=[0, 1])
    assert a is b  # a handcrafted descriptor has no patch frame: described once
