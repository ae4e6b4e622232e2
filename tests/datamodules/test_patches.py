from dataclasses import replace

import numpy as np
import pytest

from datamodules.errors import DataError
from datamodules.patches import EMPTY, PatchExtractor, PatchParams, channel_names, decode, extract_patches
from datamodules.scans.synthetic.sequence import SyntheticSequence

EXACT = PatchParams(cube_size=1.6, grid_factor=0)
GRID = PatchParams(cube_size=1.6)  # the default pre-aggregation


def _wall(x: float, spacing: float = 0.01):
    """A dense wall facing the sensor at distance x, covering y, z in [-1, 1]."""
    g = np.arange(-1.0, 1.0, spacing) + spacing / 2
    y, z = np.meshgrid(g, g)
    pts = np.stack([np.full(y.size, x), y.ravel(), z.ravel()], 1)
    return pts, np.full(len(pts), 0.3)


@pytest.mark.parametrize("params", [EXACT, GRID])
def test_plane_at_known_offset_gives_constant_depth(params):
    pts, inten = _wall(10.3)
    codes, counts = extract_patches(pts, inten, np.array([[10.0, 0.0, 0.0]]), params)
    patch = decode(codes)[0]
    assert (patch != EMPTY).all()  # the wall fills the whole cube face
    np.testing.assert_allclose(patch[0], 0.3 / 1.6 + 0.5, atol=1 / 254)
    np.testing.assert_allclose(patch[1], 0.3, atol=1 / 254)
    assert counts[0] == 160 * 160


def test_one_point_lands_in_its_voxel():
    key = np.array([[10.0, 0.0, 0.0]])
    point = np.array([[10.1, -0.2625, -0.3125]])  # right (-y here) +0.2625 m, up -0.3125 m, depth +0.1 m
    patch = decode(extract_patches(point, np.array([0.42]), key, EXACT)[0])[0]
    occupied = np.argwhere(patch[0] != EMPTY)
    assert occupied.tolist() == [[44, 42]]  # row (0 = top) 0.8+0.3125 = 44.5 voxels down; col 42.5
    assert patch[0, 44, 42] == pytest.approx(0.1 / 1.6 + 0.5, abs=1 / 254)
    assert patch[1, 44, 42] == pytest.approx(0.42, abs=1 / 254)


@pytest.mark.parametrize("frame, key, point", [
    ("view", [10, 0, 0], [10, -0.5125, 0.3125]),   # looking along +x, right is -y
    ("view", [0, 10, 0], [0.5125, 10, 0.3125]),    # along +y, right is +x
    ("view", [-10, 0, 0], [-10, 0.5125, 0.3125]),  # along -x, right is +y
    ("sensor", [0, 10, 0], [0, 9.4875, 0.3125]),   # fixed frame: right is -y wherever the keypoint is
])
def test_a_point_on_the_viewer_right_lands_right_of_centre(frame, key, point):
    params = PatchParams(cube_size=1.6, frame=frame, grid_factor=0)
    patch = extract_patches(np.array([point]), np.array([0.5]), np.array([key], float), params)[0][0]
    (row, col), = np.argwhere(patch[0] > 0).tolist()
    assert (row, col) == (19, 52)  # 0.3125 m above, 0.5125 m right of the centre: 12.5 and 20.5 voxels


def test_empty_voxels_stay_distinguishable_from_zero_values():
    # A dark point (intensity 0) at the near face of the cube: both channels read 0, not EMPTY.
    point = np.array([[9.2 + 1e-6, -0.0125, 0.0125]])
    codes, _ = extract_patches(point, np.array([0.0]), np.array([[10.0, 0.0, 0.0]]), EXACT)
    patch = decode(codes)[0]
    assert (patch[:, 31, 32] == 0.0).all()
    assert (patch == EMPTY).sum() == 2 * (64 * 64 - 1)


def test_view_frame_follows_the_bearing():
    # The same wall seen at bearing 90 degrees: in the view frame the patch is the same.
    pts, inten = _wall(10.3)
    turned = pts @ np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]]).T
    a = extract_patches(pts, inten, np.array([[10.0, 0, 0]]), EXACT)[0]
    b = extract_patches(turned, inten, np.array([[0.0, 10.0, 0]]), EXACT)[0]
    np.testing.assert_array_equal(a, b)
    sensor = PatchParams(cube_size=1.6, frame="sensor", grid_factor=0)
    c = extract_patches(turned, inten, np.array([[0.0, 10.0, 0]]), sensor)[0]
    assert (c[0, 0] > 0).sum() < (a[0, 0] > 0).sum() / 10  # the fixed frame sees the wall edge-on


@pytest.fixture(scope="module")
def frame():
    return SyntheticSequence("hdl64e", seed=5, frames=1)[0]


def test_rotating_the_scan_about_z_leaves_view_patches_unchanged(frame):
    angle = np.deg2rad(37.0)
    rot = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]])
    keys = frame.points[::400]
    for params, share in ((EXACT, 0.999), (GRID, 0.85)):  # see the patches module docstring
        a = extract_patches(frame.points, frame.intensity, keys, params)[0]
        b = extract_patches(frame.points @ rot.T, frame.intensity, keys @ rot.T, params)[0]
        occupied = (a[:, 0] > 0) | (b[:, 0] > 0)
        same = (np.abs(a.astype(int) - b.astype(int)) <= 1).all(axis=1)
        assert same[occupied].mean() >= share, params


def test_counts_match_brute_force(frame):
    keys = frame.points[::997].astype(np.float64)
    counts = PatchExtractor(frame.points, frame.intensity, EXACT).counts(keys)
    pts = frame.points.astype(np.float64)
    for k, n in zip(keys, counts):
        d = np.array([k[0], k[1], 0.0]) / np.hypot(k[0], k[1])
        r = np.array([d[1], -d[0], 0.0])
        o = pts - k
        inside = (np.abs(o @ d) <= 0.8) & (np.abs(o @ r) < 0.8) & (np.abs(o[:, 2]) < 0.8)
        assert n == inside.sum()


def test_grid_patches_agree_with_exact_ones(frame):
    keys = frame.points[::300]
    exact = extract_patches(frame.points, frame.intensity, keys, EXACT)[0]
    grid = extract_patches(frame.points, frame.intensity, keys, GRID)[0]
    occ_e, occ_g = exact[:, 0] > 0, grid[:, 0] > 0
    assert (occ_e & occ_g).sum() / (occ_e | occ_g).sum() > 0.98


def test_decode_selects_channels():
    codes = np.zeros((3, 2, 64, 64), np.uint8)
    codes[:, 1, 0, 0] = 255
    assert decode(codes, ("intensity",)).shape == (3, 1, 64, 64)
    assert decode(codes, ("intensity",))[0, 0, 0, 0] == 1.0
    with pytest.raises(DataError, match="data.channels"):
        decode(codes, ("colour",))


def test_decode_maps_codes_to_values_and_zero_to_empty():
    codes = np.arange(256, dtype=np.uint8).reshape(1, 4, 8, 8)  # two scales of (depth, intensity)
    values = decode(codes)
    assert values.dtype == np.float32 and values.shape == (1, 4, 8, 8)
    assert values[0, 0, 0, 0] == EMPTY and values[0, 0, 0, 1] == 0.0 and values[0, 3, 7, 7] == 1.0
    np.testing.assert_array_equal(values.ravel()[1:], (np.arange(1, 256, dtype=np.float32) - 1) / np.float32(254))
    np.testing.assert_array_equal(decode(codes, ("intensity",)), values[:, [1, 3]])  # each scale's intensity


@pytest.mark.parametrize("params", [EXACT, GRID])
def test_scales_hold_the_same_keypoint_in_larger_cubes(params):
    pts, inten = _wall(10.3)  # 2 m x 2 m, 0.3 m behind the keypoint
    key = np.array([[10.0, 0.0, 0.0]])
    two = replace(params, scales=(1.0, 2.0))
    codes, counts = extract_patches(pts, inten, key, two)
    assert codes.shape == (1, 4, 64, 64) and two.code_channels == 4
    np.testing.assert_array_equal(codes[:, :2], extract_patches(pts, inten, key, params)[0])
    assert counts[0] == 160 * 160  # the points of the 1.6 m cube, as without scales
    big = decode(codes)[0, 2:]  # the 3.2 m cube: the wall fills its middle 2 m, rows and columns 12..51
    occupied = np.argwhere(big[0] != EMPTY)
    assert occupied.min(0).tolist() == [12, 12] and occupied.max(0).tolist() == [51, 51] and len(occupied) == 40 * 40
    np.testing.assert_allclose(big[0][big[0] != EMPTY], 0.3 / 3.2 + 0.5, atol=1 / 254)
    np.testing.assert_allclose(big[1][big[1] != EMPTY], 0.3, atol=1 / 254)


def test_decode_keeps_the_selected_channels_of_every_scale():
    codes = np.arange(1, 5, dtype=np.uint8)[None, :, None, None] * np.ones((2, 4, 3, 3), np.uint8)
    np.testing.assert_allclose(decode(codes, ("intensity",))[0, :, 0, 0], (np.array([2, 4]) - 1) / 254)
    np.testing.assert_allclose(decode(codes)[0, :, 0, 0], (np.arange(1, 5) - 1) / 254)
    assert channel_names(("intensity",), PatchParams(scales=(1.0, 1.5))) == ("intensity 1.6 m", "intensity 2.4 m")
    assert channel_names(("depth", "intensity"), PatchParams()) == ("depth", "intensity")


@pytest.mark.parametrize("bad", [{"cube_size": 0.0}, {"cube_size": -1.0}, {"frame": "world"}, {"scales": ()},
                                 {"scales": (1.0, 0.0)}, {"scales": ([1.0],)}, {"scales": 5}])
def test_bad_patch_config(bad):
    with pytest.raises(DataError, match="data.patch"):
        PatchParams(**bad)


def test_a_repeated_scale_is_refused():
    with pytest.raises(DataError, match=r"data.patch.scales=\[1, 1.0\]: give one or more distinct cube edges"):
        PatchParams(scales=(1, 1.0))
