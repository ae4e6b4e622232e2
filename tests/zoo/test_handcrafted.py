import numpy as np
import open3d as o3d
import pytest

from zoo.handcrafted.neighbourhoods import normals
from zoo.handcrafted.shape_context import azimuth_shifts, shape_context_3d
from zoo.handcrafted.shot import shot
from zoo.registry import HANDCRAFTED


def _plane(n=4000, seed=0):
    """A horizontal plane 1.7 m below a sensor, 8 m ahead."""
    xy = np.random.default_rng(seed).uniform([6, -2], [10, 2], (n, 2))
    return np.c_[xy, np.full(n, -1.7)]


def _corner(n=6000, seed=1):
    """Floor and two walls meeting at (8, 0, -1.7), seen from the origin."""
    rng = np.random.default_rng(seed)
    a = rng.uniform(0, 1.5, (n // 3, 2))
    floor = np.c_[8 - a[:, 0], a[:, 1] - 0.75, np.full(n // 3, -1.7)]
    wall_x = np.c_[np.full(n // 3, 8.0), a[:, 1] - 0.75, -1.7 + a[:, 0]]
    wall_y = np.c_[8 - a[:, 0], np.full(n // 3, 0.75), -1.7 + a[:, 1]]
    return np.concatenate([floor, wall_x, wall_y])


def _before_and_after_motion(describe, seed=2):
    """Descriptors of corner keypoints, and of the same keypoints after a rigid motion of the cloud. The
    corner has 2 mm of noise: on exact planes, points lie on 3DSC's equator bin edge, where rounding
    differences of 1e-11 in the normal (another normal estimator) move whole planes between bins; SHOT's
    invariance is tested on the same noisy corner."""
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    rot, t = q * np.sign(np.linalg.det(q)), np.array([0.3, -0.2, 0.1])
    pts = _corner() + np.random.default_rng(5).normal(0, 0.002, (6000, 3))
    keys = pts[::300]
    return describe(pts, keys, 1.0), describe(pts @ rot.T + t, keys @ rot.T + t, 1.0)


@pytest.mark.parametrize("name", HANDCRAFTED.names())
def test_sizes_and_finite_values(name):
    fn, size = HANDCRAFTED.get(name), HANDCRAFTED.info(name)["size"]
    pts = _corner()
    out = fn(pts, pts[::500], 0.8)
    assert out.shape == (len(pts[::500]), size) and np.isfinite(out).all()


def test_shot_is_unit_norm_and_flat_on_a_plane():
    pts = _plane()
    keys = pts[:20]
    d = shot(pts, keys, 1.0)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-5)
    hist = d.reshape(len(keys), 32, 11)
    # all normals parallel to the frame's z: every vote lands in an end bin of the cosine histogram
    end = (hist[:, :, 0] ** 2 + hist[:, :, 10] ** 2).sum(axis=1)
    assert (end > 0.95).all()


def test_shot_spreads_over_cosines_at_a_corner():
    pts = _corner()
    key = np.array([[7.9, 0.65, -1.6]])
    d = shot(pts, pts[np.argmin(np.linalg.norm(pts - key, axis=1))][None], 1.0).reshape(32, 11)
    assert ((d ** 2).sum(axis=0) > 0.05).sum() >= 2


def test_shot_is_invariant_to_rigid_motion():
    a, b = _before_and_after_motion(shot)
    similar = (a * b).sum(axis=1)
    assert np.median(similar) > 0.99 and (similar > 0.95).mean() > 0.8


def test_3dsc_is_invariant_up_to_its_azimuth_shift():
    a, b = _before_and_after_motion(shape_context_3d)
    best = np.array([np.linalg.norm(azimuth_shifts(x) - y, axis=1).min() for x, y in zip(a, b)])
    other = np.linalg.norm(a - np.roll(b, 1, axis=0), axis=1)  # another keypoint's descriptor
    assert np.median(best) < 0.5 * np.median(other)
    assert (a >= 0).all() and (a.sum(axis=1) > 0).all()


def test_3dsc_on_a_plane_keeps_to_the_equator():
    pts = _plane()
    d = shape_context_3d(pts, pts[:10], 1.0).reshape(10, 11, 12, 15)
    by_elevation = d.sum(axis=(1, 3))
    assert (by_elevation[:, 5:7].sum(axis=1) / by_elevation.sum(axis=1) > 0.9).all()


def test_repeated_keypoints_get_repeated_descriptors():
    pts = _corner()
    keys = pts[[10, 500, 10, 900, 500]]
    for name in ("fpfh", "shot"):  # 3DSC draws a random azimuth reference per keypoint, as PCL does
        fn = HANDCRAFTED.get(name)
        d = fn(pts, keys, 0.8)
        assert len(d) == 5 and np.array_equal(d[0], d[2]) and np.array_equal(d[1], d[4]), name


def test_fpfh_histograms_are_normalised():
    pts = _corner()
    d = HANDCRAFTED.get("fpfh")(pts, pts[::400], 0.8)
    sums = d.reshape(len(d), 3, 11).sum(axis=2)
    # Open3D: each angle histogram is the keypoint's SPFH (sum 100) plus the normalised weighted
    # neighbour SPFHs (sum 100)
    np.testing.assert_allclose(sums, 200.0, rtol=1e-3)


def test_normals_equal_open3d_tensor_normals():
    pts = _corner()
    cloud = o3d.t.geometry.PointCloud(o3d.core.Tensor(pts))
    cloud.estimate_normals(max_nn=30, radius=0.5)
    cloud.orient_normals_towards_camera_location(o3d.core.Tensor(np.zeros(3)))
    np.testing.assert_allclose(normals(pts), cloud.point.normals.numpy(), atol=1e-6)
    assert (np.einsum("ij,ij->i", normals(pts), pts) < 0).all()  # towards the sensor at the origin
