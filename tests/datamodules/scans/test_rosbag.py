"""ROS bags written with rosbags' own writers (ROS 1, ROS 2 MCAP) read back exactly, as sequences."""
import numpy as np
import pytest

from datamodules.errors import DataError
from datamodules.scans.folder import FolderSequence
from datamodules.scans.io import write_bin
from datamodules.scans.poses import relative_to_first, write_poses
from datamodules.scans.rosbag import RosbagSequence, cloud_arrays, write_bag
from datamodules.scans.synthetic.sequence import SyntheticSequence


@pytest.fixture(scope="module")
def frames():
    seq = SyntheticSequence("hdl64e", seed=5, frames=3)
    return [(s.points, s.intensity) for s in seq], relative_to_first(seq.poses)


@pytest.mark.parametrize("ros, name", [(1, "drive.bag"), (2, "drive")])
def test_a_written_bag_reads_back_exactly(frames, tmp_path, ros, name):
    clouds, exact = frames
    write_bag(tmp_path / name, clouds, topic="/velodyne_points", ros=ros)
    write_poses(tmp_path / "poses.txt", exact)
    seq = RosbagSequence(tmp_path / name, poses=tmp_path / "poses.txt", sensor="hdl64e")
    assert len(seq) == 3 and seq.topic == "/velodyne_points"
    for (points, intensity), scan, pose in zip(clouds, seq, exact):
        np.testing.assert_array_equal(scan.points, points)
        np.testing.assert_array_equal(scan.intensity, intensity)
        np.testing.assert_allclose(scan.pose, pose, atol=1e-9)


def test_a_bag_gives_the_poses_and_scans_of_the_same_frames_in_a_folder(frames, tmp_path):
    clouds, _ = frames
    write_bag(tmp_path / "drive.bag", clouds, ros=1)
    for i, (points, intensity) in enumerate(clouds):
        write_bin(tmp_path / f"{i:04d}.bin", points, intensity)
    icp = {"window": 1}
    bag = RosbagSequence(tmp_path / "drive.bag", icp=icp, cache_dir=tmp_path / "cache")
    folder = FolderSequence(tmp_path, icp=icp, cache_dir=tmp_path / "cache")
    np.testing.assert_allclose(bag.poses, folder.poses, atol=1e-9)  # the same ICP on the same points
    assert bag.estimated_poses_file != folder.estimated_poses_file


def test_bags_without_the_topic_or_with_another_type_name_the_topics(frames, tmp_path):
    write_bag(tmp_path / "a.bag", frames[0][:1], topic="/points", ros=1)
    with pytest.raises(DataError, match=r"a\.bag: no topic '/lidar'; its PointCloud2 topics: /points"):
        RosbagSequence(tmp_path / "a.bag", topic="/lidar")
    with pytest.raises(DataError, match=r"absent\.bag: no such bag"):
        RosbagSequence(tmp_path / "absent.bag")
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    with Writer(tmp_path / "b.bag") as writer:
        conn = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
        writer.write(conn, 1, store.serialize_ros1(store.types["std_msgs/msg/String"](data="hi"), "std_msgs/msg/String"))
    with pytest.raises(DataError, match=r"topic /chatter carries std_msgs/msg/String, not sensor_msgs/msg/PointCloud2"):
        RosbagSequence(tmp_path / "b.bag", topic="/chatter")
    with pytest.raises(DataError, match=r"b\.bag: 0 PointCloud2 topics \(none\); name one"):
        RosbagSequence(tmp_path / "b.bag")


def test_a_cloud_without_xyz_names_its_fields():
    from rosbags.typesys import Stores, get_typestore

    types = get_typestore(Stores.LATEST).types
    field = types["sensor_msgs/msg/PointField"](name="range", offset=0, datatype=7, count=1)
    header = types["std_msgs/msg/Header"](stamp=types["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id="")
    msg = types["sensor_msgs/msg/PointCloud2"](header=header, height=1, width=2, fields=[field], is_bigendian=False,
                                               point_step=4, row_step=8, data=np.zeros(8, np.uint8), is_dense=True)
    with pytest.raises(DataError, match=r"frame 0: the PointCloud2 has no field x, y, z \(fields: range\)"):
        cloud_arrays(msg, "frame 0")


def _cloud(fields, data, width, point_step, row_step=None, height=1):
    from rosbags.typesys import Stores, get_typestore

    types = get_typestore(Stores.LATEST).types
    fields = [types["sensor_msgs/msg/PointField"](name=n, offset=o, datatype=t, count=1) for n, o, t in fields]
    header = types["std_msgs/msg/Header"](stamp=types["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id="")
    return types["sensor_msgs/msg/PointCloud2"](header=header, height=height, width=width, fields=fields,
                                                is_bigendian=False, point_step=point_step,
                                                row_step=row_step or width * point_step, data=data, is_dense=True)


def test_16_bit_fields_scale_by_their_type_and_the_field_can_be_named():
    # an Ouster-like point: x, y, z float32, intensity (signal) float32, reflectivity uint16, and padding
    dtype = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("intensity", "<f4"), ("reflectivity", "<u2"),
                      ("pad", "V6")])
    points = np.zeros(3, dtype)
    points["x"], points["intensity"], points["reflectivity"] = [1, 2, 3], [900.0, 3000.0, 40.0], [100, 65535, 200]
    fields = [("x", 0, 7), ("y", 4, 7), ("z", 8, 7), ("intensity", 12, 7), ("reflectivity", 16, 4)]
    msg = _cloud(fields, points.view(np.uint8), 3, dtype.itemsize)
    xyz, signal = cloud_arrays(msg, "f")
    np.testing.assert_array_equal(xyz[:, 0], [1, 2, 3])
    np.testing.assert_array_equal(signal, [900, 3000, 40])  # float: as given (make_scan refuses > 255)
    _, reflectivity = cloud_arrays(msg, "f", intensity_field="reflectivity")
    np.testing.assert_allclose(reflectivity, np.array([100, 65535, 200]) / 65535)  # the type's range, every frame
    with pytest.raises(DataError, match=r"f: no intensity field 'signal' \(fields: x, y, z, intensity, reflectivity\)"):
        cloud_arrays(msg, "f", intensity_field="signal")


def test_a_padded_row_is_read_and_a_short_message_refused():
    values = np.arange(12, dtype="<f4").reshape(2, 2, 3)  # 2 rows of 2 points, each row padded by 8 bytes
    rows = np.concatenate([values.reshape(2, -1).view(np.uint8), np.zeros((2, 8), np.uint8)], axis=1)
    fields = [("x", 0, 7), ("y", 4, 7), ("z", 8, 7)]
    with pytest.warns(UserWarning, match="no intensity or reflectivity field"):
        xyz, _ = cloud_arrays(_cloud(fields, rows.reshape(-1), 2, 12, row_step=32, height=2), "f")
    np.testing.assert_array_equal(xyz, values.reshape(-1, 3))
    with pytest.raises(DataError, match=r"f: 40 bytes of data for 2 rows of 32 bytes .* malformed"):
        cloud_arrays(_cloud(fields, rows.reshape(-1)[:40], 2, 12, row_step=32, height=2), "f")


def test_a_damaged_bag_is_one_clear_error(tmp_path):
    (tmp_path / "empty.bag").write_bytes(b"")
    (tmp_path / "garbage.bag").write_bytes(b"not a bag at all" * 10)
    for name in ("empty.bag", "garbage.bag"):
        with pytest.raises(DataError, match=rf"{name}: not a readable ROS bag"):
            RosbagSequence(tmp_path / name)
