import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from hydra.errors import MissingConfigException

from datamodules.errors import DataError
from datamodules.scans.sensor import SENSOR_CONFIGS, load_sensor
from datamodules.scans.synthetic.sequence import SyntheticSequence
from tests.conftest import static_offsets


@pytest.fixture(scope="module")
def seq64():
    return SyntheticSequence("hdl64e", seed=0, frames=10)


@pytest.fixture(scope="module")
def frame64(seq64):
    return seq64[0]


def _laser_of(scan, sensor):
    """Index of the configured elevation each point lies on, and the angular distance to it (deg)."""
    elev = np.degrees(np.arctan2(scan.points[:, 2], np.linalg.norm(scan.points[:, :2], axis=1)))
    angles = np.asarray(sensor.elevations_deg)
    nearest = np.abs(elev[:, None] - angles[None, :]).argmin(axis=1)
    return nearest, np.abs(elev - angles[nearest])


def test_hdl64e_frame_size_and_rings(frame64):
    sensor = load_sensor("hdl64e")
    assert 90_000 <= len(frame64) <= 130_000
    laser, offset = _laser_of(frame64, sensor)
    assert offset.max() < 0.01  # every return lies on a configured beam
    assert len(np.unique(laser)) == 64
    assert sensor.elevations_deg[0] == 2.0 and sensor.elevations_deg[-1] == -24.8
    spacing = -np.diff(sensor.elevations_deg)
    assert spacing[:31].mean() < 0.4 < spacing[32:].mean()  # two blocks, non-uniform


def test_hdl32e_has_32_rings():
    scan = SyntheticSequence("hdl32e", seed=1, frames=2)[0]
    laser, offset = _laser_of(scan, load_sensor("hdl32e"))
    assert offset.max() < 0.01 and len(np.unique(laser)) == 32


def test_intensity_spread_and_quantisation(seq64, frame64):
    i = frame64.intensity
    assert 0.0 <= i.min() and i.max() <= 1.0
    np.testing.assert_allclose(i * 100, np.round(i * 100), atol=1e-3)
    assert len(np.unique(i)) > 40
    classes = seq64.object_classes
    for kind in ("road", "building", "car"):
        sel = np.isin(frame64.object_ids, [k for k, v in classes.items() if v == kind])
        assert sel.sum() > 1000 and np.std(i[sel]) > 0.02 and len(np.unique(i[sel])) > 15, kind
    markings = np.isin(frame64.object_ids, [k for k, v in classes.items() if v == "marking"])
    road = np.isin(frame64.object_ids, [k for k, v in classes.items() if v == "road"])
    assert i[markings].mean() > 2 * i[road].mean()


def test_seeds_give_different_scenes_and_are_reproducible(frame64):
    again = SyntheticSequence("hdl64e", seed=0, frames=10)[0]
    np.testing.assert_array_equal(again.points, frame64.points)
    other = SyntheticSequence("hdl64e", seed=1, frames=10)
    assert len(other.street.static) != len(SyntheticSequence("hdl64e", seed=0, frames=10).street.static)


def test_points_are_noisy_versions_of_exact_surface(seq64, frame64):
    static = np.isin(frame64.object_ids, [k for k, v in seq64.object_classes.items() if v != "moving_car"])
    err = np.linalg.norm(frame64.world_points[static] - frame64.surface[static], axis=1)
    assert 0.01 < np.median(err) < 0.03 and err.max() < 0.2


def test_exact_correspondences(seq64, frame64):
    idx = np.arange(0, len(frame64), 50)
    assert (SyntheticSequence.exact_correspondences(frame64, frame64, idx) == idx).all()
    later = seq64[2]
    match = SyntheticSequence.exact_correspondences(frame64, later, idx, max_distance=0.1)
    ok = match >= 0
    assert ok.mean() > 0.5
    assert (frame64.object_ids[idx[ok]] == later.object_ids[match[ok]]).all()
    gap = np.linalg.norm(frame64.surface[idx[ok]] - later.surface[match[ok]], axis=1)
    assert gap.max() <= 0.1


def test_moving_cars_move(seq64):
    classes = seq64.object_classes
    movers = [k for k, v in classes.items() if v == "moving_car"]
    assert len(movers) == 2
    a, b = seq64.street.movers[0].pose(0.0), seq64.street.movers[0].pose(0.5)
    assert np.linalg.norm(a[:3, 3] - b[:3, 3]) > 1.0


def test_unknown_sensor():
    with pytest.raises(DataError, match=r"unknown sensor 'nope' \(key sensor\): choose one of hdl32e, hdl64e"):
        SyntheticSequence("nope")
    with initialize_config_dir(str(SENSOR_CONFIGS.parent), version_base="1.3"):
        with pytest.raises(MissingConfigException, match="sensor/nope"):
            compose("simulate", overrides=["sensor=nope", "out=x"])


def test_motion_distortion_fires_each_column_from_where_the_sensor_was():
    plain, raw = (SyntheticSequence("hdl64e", seed=4, frames=3, motion_distortion=d) for d in (False, True))
    speed = np.linalg.norm(plain.poses[1, :3, 3] - plain.poses[0, :3, 3]) * plain.rate_hz
    offset, azimuth = static_offsets(raw[1], raw)
    front, side, back = (np.abs(azimuth - a) < 10 for a in (0.0, 90.0, 170.0))
    assert np.median(offset[front]) < 0.05  # the frame's pose is the forward-facing one
    assert np.median(offset[side]) == pytest.approx(speed * 0.25 / plain.rate_hz, rel=0.2)
    assert np.median(offset[back]) == pytest.approx(speed * (170 / 360) / plain.rate_hz, rel=0.2)
    assert np.median(static_offsets(plain[1], plain)[0]) < 0.05
    np.testing.assert_allclose(raw.poses, plain.poses)


def test_foliage_returns_come_from_inside_the_crowns():
    import open3d as o3d

    seq = SyntheticSequence("hdl64e", seed=4, frames=1, scene={"foliage_scatter": 0.4})
    scan, mesh = seq[0], seq.street.static
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(mesh.vertices), o3d.core.Tensor(mesh.triangles))
    depth = scene.compute_distance(o3d.core.Tensor(scan.surface.astype(np.float32))).numpy()
    classes = seq.object_classes
    foliage = np.isin(scan.object_ids, [k for k, c in classes.items() if c in ("tree", "bush")])
    solid = np.isin(scan.object_ids, [k for k, c in classes.items() if c in ("building", "road")])
    assert foliage.sum() > 1000 and (depth[foliage] > 0.01).mean() > 0.5  # trunks (not scattering) the rest
    assert 0.1 < np.percentile(depth[foliage], 90) < 1.0
    assert np.percentile(depth[solid], 99) < 1e-3
