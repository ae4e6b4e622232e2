import warnings

import numpy as np
import open3d as o3d
import pytest

from datamodules.errors import DataError
from datamodules.scans import io
from datamodules.scans.files import frame_files
from datamodules.scans.io import read_bin, read_frame, write_bin
from datamodules.scans.scan import make_scan


def test_make_scan_drops_non_finite_and_no_returns_and_rescales_255():
    pts = np.array([[1, 2, 3], [np.nan, 0, 0], [0, 0, 0], [4, 5, 6]], np.float32)  # (0, 0, 0): a driver's no-return
    scan = make_scan(pts, np.array([255.0, 10.0, 7.0, 51.0]), np.eye(4), "x", "f")
    assert len(scan) == 2
    np.testing.assert_allclose(scan.intensity, [1.0, 0.2])


def test_scan_without_finite_point_names_source():
    with pytest.raises(DataError, match="frame7.bin: no finite point"):
        make_scan(np.full((5, 3), np.inf), np.zeros(5), np.eye(4), "x", "frame7.bin")


def test_bin_round_trip(tmp_path):
    pts = np.random.default_rng(0).normal(size=(100, 3)).astype(np.float32)
    inten = np.linspace(0, 1, 100, dtype=np.float32)
    write_bin(tmp_path / "a.bin", pts, inten)
    p, i = read_bin(tmp_path / "a.bin")
    np.testing.assert_array_equal(p, pts)
    np.testing.assert_array_equal(i, inten)


def test_bin_of_wrong_size_is_rejected(tmp_path):
    bad = tmp_path / "000001.bin"
    bad.write_bytes(b"\0" * 20)
    with pytest.raises(DataError, match=r"000001\.bin: 20 bytes is not a whole number"):
        read_bin(bad)


def _write_pcd(path, points, intensity=None):
    cloud = o3d.t.geometry.PointCloud(o3d.core.Tensor(points.astype(np.float32)))
    if intensity is not None:
        cloud.point.intensity = o3d.core.Tensor(intensity.astype(np.float32)[:, None])
    o3d.t.io.write_point_cloud(str(path), cloud)


def test_pcd_and_ply_with_intensity(tmp_path):
    pts = np.random.default_rng(1).normal(size=(50, 3))
    inten = np.linspace(0, 0.9, 50)
    for name in ("a.pcd", "a.ply"):
        _write_pcd(tmp_path / name, pts, inten)
        p, i = read_frame(tmp_path / name)
        np.testing.assert_allclose(p, pts, atol=1e-6)
        np.testing.assert_allclose(i, inten, atol=1e-6)


def test_pcd_without_intensity_reads_zero_and_warns_once(tmp_path, monkeypatch):
    monkeypatch.setattr(io, "_warned_no_intensity", set())
    pts = np.random.default_rng(2).normal(size=(30, 3))
    for name in ("0.pcd", "1.pcd"):
        _write_pcd(tmp_path / name, pts)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        _, i0 = read_frame(tmp_path / "0.pcd")
        _, i1 = read_frame(tmp_path / "1.pcd")
    assert not i0.any() and not i1.any()
    assert len([w for w in caught if "no 'intensity' field" in str(w.message)]) == 1


def test_real_pcd_samples(real_data):
    p, i = read_frame(real_data / "hdl64e_drive_pcd" / "0000000000.pcd")
    assert 100_000 < len(p) < 140_000 and 0.0 <= i.min() and i.max() <= 1.0
    p, i = read_frame(real_data / "hdl32e_pair" / "251370668.pcd")
    scan = make_scan(p, i, np.eye(4), "hdl32e", "pair")
    assert i.max() > 1.0 and scan.intensity.max() <= 1.0


@pytest.mark.parametrize("value, message", [(4000.0, r"f\.pcd: intensities up to 4000, above 255 \(16-bit\?"),
                                            (-0.5, r"f\.pcd: negative intensities \(down to -0\.5\)")])
def test_intensities_outside_0_255_are_refused(value, message):
    with pytest.raises(DataError, match=message):
        make_scan(np.ones((3, 3)), np.array([0.2, value, 10.0]), np.eye(4), "x", "f.pcd")


def test_las_and_laz_read_the_sensor_frame_points_and_16_bit_intensity(tmp_path):
    laspy = pytest.importorskip("laspy")
    rng = np.random.default_rng(0)
    pts = rng.uniform(-50, 50, size=(200, 3))
    for name, intensity, expected in (("a.las", np.arange(200) * 300, np.arange(200) * 300 / 65535),
                                      ("b.laz", np.arange(200), np.arange(200) / 255)):
        las = laspy.LasData(laspy.LasHeader(point_format=3, version="1.2"))
        las.header.scales, las.header.offsets = [0.001] * 3, [0.0] * 3
        las.x, las.y, las.z = pts.T
        las.intensity = intensity.astype(np.uint16)
        las.write(tmp_path / name)
        p, i = read_frame(tmp_path / name)
        np.testing.assert_allclose(p, pts, atol=6e-4)  # the file's millimetre scale
        np.testing.assert_allclose(make_scan(p, i, np.eye(4), "x", name).intensity, expected, atol=1e-6)
    las.x = pts[:, 0] + 500_000.0  # UTM eastings: a georeferenced export
    las.write(tmp_path / "geo.las")
    with pytest.raises(DataError, match=r"geo\.las: points up to 50\d+ m from the origin \(georeferenced\?\)"):
        read_frame(tmp_path / "geo.las")


def test_suffixes_are_read_in_any_case(tmp_path):
    pts = np.random.default_rng(1).normal(size=(50, 3)).astype(np.float32)
    _write_pcd(tmp_path / "a.pcd", pts, np.full(50, 0.5))
    (tmp_path / "a.pcd").rename(tmp_path / "A.PCD")
    p, i = read_frame(tmp_path / "A.PCD")
    np.testing.assert_allclose(p, pts, atol=1e-6)
    assert frame_files(tmp_path) == [tmp_path / "A.PCD"]
