import numpy as np
import pytest

from datamodules.frames import scene_direction, surface_directions, surface_normals, view_directions
from datamodules.patches import PatchExtractor, PatchParams
from datamodules.scans.synthetic.sequence import SyntheticSequence

SURFACE = PatchParams(cube_size=1.6, frame="surface", grid_factor=0)


def _yaw(degrees: float) -> np.ndarray:
    a = np.deg2rad(degrees)
    return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])


def _angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Degrees between rows of two (K, 2) unit direction arrays."""
    return np.degrees(np.arccos(np.clip((a * b).sum(1), -1.0, 1.0)))


def _overlap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per patch, the intersection over union of two patch sets' occupied voxels."""
    occupied_a, occupied_b = a[:, 0] > 0, b[:, 0] > 0
    return (occupied_a & occupied_b).sum((1, 2)) / np.maximum((occupied_a | occupied_b).sum((1, 2)), 1)


def _street_side(sensor_x: float) -> tuple[np.ndarray, np.ndarray]:
    """What a sensor at (sensor_x, 0, 0) sees of a facade along x at y = 6 and flat ground at z = -1.7,
    in its own frame: the facade's front (y < 6) and the ground in front of it, on a 5 cm grid."""
    s = np.arange(-6.0, 6.0, 0.05)
    x, z = np.meshgrid(s, np.arange(-1.7, 2.0, 0.05))
    wall = np.stack([x.ravel(), np.full(x.size, 6.0), z.ravel()], 1)
    gx, gy = np.meshgrid(s, np.arange(-3.0, 6.0, 0.05))
    ground = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, -1.7)], 1)
    world = np.concatenate([wall, ground])
    return world - [sensor_x, 0.0, 0.0], np.r_[np.ones(len(wall), bool), np.zeros(len(ground), bool)]


def test_a_facade_seen_from_10_m_further_along_the_street_gets_the_same_frame():
    a, on_wall = _street_side(0.0)
    b, _ = _street_side(10.0)
    keys = np.array([[2.0, 6.0, 0.5], [-3.0, 6.0, -1.0], [4.0, 6.0, 1.5]])  # on the facade, world frame
    da, defined_a = surface_directions(*surface_normals(a, 0.2), keys, 0.8)
    db, defined_b = surface_directions(*surface_normals(b, 0.2), keys - [10.0, 0, 0], 0.8)
    assert defined_a.all() and defined_b.all()
    np.testing.assert_allclose(da, [[0.0, 1.0]] * 3, atol=0.02)  # into the facade, whatever the bearing
    np.testing.assert_allclose(db, da, atol=0.02)
    assert (_angle(view_directions(keys), view_directions(keys - [10.0, 0, 0])) > 30).all()  # the view frame turns
    # Flat ground: vertical normals give no horizontal direction; the view bearing stands in.
    ground = np.array([[1.0, 2.0, -1.7], [-4.0, 0.5, -1.7]])
    dg, defined_g = surface_directions(*surface_normals(a, 0.2), ground, 0.8)
    assert not defined_g.any()
    np.testing.assert_allclose(dg, view_directions(ground))


@pytest.fixture(scope="module")
def scan():
    return SyntheticSequence("hdl64e", seed=5, frames=1)[0]


def test_turning_the_scan_about_the_sensor_turns_the_surface_frame_with_it(scan):
    rot = _yaw(37.0)
    keys = scan.points[::300].astype(np.float64)
    da, ok_a = PatchExtractor(scan.points, scan.intensity, SURFACE).directions(keys)
    db, ok_b = PatchExtractor(scan.points @ rot.T, scan.intensity, SURFACE).directions(keys @ rot.T)
    both = ok_a & ok_b
    assert both.mean() > 0.3 and (ok_a != ok_b).mean() < 0.02
    # The normals' thinning grid is aligned with the sensor axes, so frames agree up to a few degrees
    # (measured at 37 degrees: median 0.9, 98 % within 10; exactly at multiples of 90 but for ties).
    error = _angle(da[both] @ rot[:2, :2].T, db[both])
    assert np.median(error) < 1.5 and (error < 10.0).mean() > 0.95


@pytest.mark.parametrize("degrees", [37.0, 90.0])
def test_patches_of_a_turned_scan_are_the_same_in_the_surface_frame_not_in_the_sensor_frame(scan, degrees):
    rot = _yaw(degrees)
    keys = scan.points[::300].astype(np.float64)
    overlap = {}
    for frame in ("sensor", "surface"):
        params = PatchParams(cube_size=1.6, frame=frame, grid_factor=0)
        a = PatchExtractor(scan.points, scan.intensity, params).patches(keys)[0]
        b = PatchExtractor(scan.points @ rot.T, scan.intensity, params).patches(keys @ rot.T)[0]
        overlap[frame] = _overlap(a, b).mean()
    # measured: surface 0.93 (37 degrees) and 0.98 (90), sensor 0.42 and 0.38
    assert overlap["surface"] > 0.85 and overlap["sensor"] < 0.6


def _walls(azimuth: float) -> np.ndarray:
    """Points of two long walls at right angles, their normals at `azimuth` and `azimuth` + 90 deg (sensor frame),
    standing 8 m and 11 m from the sensor, with flat ground between them, on a 10 cm grid."""
    s, z = np.meshgrid(np.arange(-15.0, 15.0, 0.1), np.arange(-1.7, 3.0, 0.1))
    s, z = s.ravel(), z.ravel()
    parts = []
    for angle, distance in ((azimuth, 8.0), (azimuth + 90.0, 11.0)):
        n = np.array([np.cos(np.deg2rad(angle)), np.sin(np.deg2rad(angle))])
        along = np.array([-n[1], n[0]])
        parts.append(np.c_[(distance * n + s[:, None] * along), z])
    gx, gy = np.meshgrid(np.arange(-8.0, 8.0, 0.1), np.arange(-8.0, 8.0, 0.1))
    parts.append(np.c_[gx.ravel(), gy.ravel(), np.full(gx.size, -1.7)])
    return np.concatenate(parts)


@pytest.mark.parametrize("azimuth", [20.0, 70.0, -100.0, 170.0])
def test_the_scene_frame_is_the_wall_direction_nearest_the_sensor_x_axis(azimuth):
    normals = surface_normals(_walls(azimuth), 0.2)[1]
    direction, defined = scene_direction(normals)
    expected = np.deg2rad((azimuth + 45.0) % 90.0 - 45.0)  # of the four wall directions, the one within 45 deg of x
    assert defined
    np.testing.assert_allclose(direction, [np.cos(expected), np.sin(expected)], atol=np.deg2rad(0.5))


def test_without_walls_the_scene_frame_is_undefined_and_the_sensor_axis_stands_in():
    gx, gy = np.meshgrid(np.arange(-20.0, 20.0, 0.1), np.arange(-20.0, 20.0, 0.1))
    ground = np.c_[gx.ravel(), gy.ravel(), np.full(gx.size, -1.7)]
    direction, defined = scene_direction(surface_normals(ground, 0.2)[1])
    assert not defined
    np.testing.assert_array_equal(direction, [1.0, 0.0])
    # Wall normals in every direction (a round tower seen from inside): no peak holds a quarter of them.
    angle = np.deg2rad(np.arange(0.0, 360.0, 0.2))
    z = np.arange(-1.7, 3.0, 0.1)
    ring = np.c_[np.repeat(10 * np.cos(angle), len(z)), np.repeat(10 * np.sin(angle), len(z)), np.tile(z, len(angle))]
    assert not scene_direction(surface_normals(ring, 0.2)[1])[1]


@pytest.mark.parametrize("degrees", [37.0, 90.0, -128.0])
def test_a_turned_scan_has_the_same_scene_patches_at_one_quarter_turn(scan, degrees):
    rot = _yaw(degrees)
    keys = scan.points[::300].astype(np.float64)
    params = PatchParams(cube_size=1.6, frame="scene", grid_factor=0)
    a = PatchExtractor(scan.points, scan.intensity, params)
    da, defined = a.directions(keys)
    assert defined.all()
    turned = PatchExtractor(scan.points @ rot.T, scan.intensity, params)
    # This scan's walls run within a degree of its x axis, so the turned scan's chosen direction is the turned
    # one less the quarter turns nearest the yaw.
    turn = int((degrees + 45.0) // 90.0) % 4
    db = turned.turned(turn).directions(keys @ rot.T)[0]
    assert (_angle(da @ rot[:2, :2].T, db) < 0.5).all()
    overlap = _overlap(a.patches(keys)[0], turned.turned(turn).patches(keys @ rot.T)[0]).mean()
    other = _overlap(a.patches(keys)[0], turned.turned(turn + 1).patches(keys @ rot.T)[0]).mean()
    # measured: 0.998 at the right quarter turn, 0.38-0.46 at the others
    assert overlap > 0.95 and other < 0.6
