# The PointCloud2 messages of one topic of a ROS bag (a ROS 1 .bag file, a ROS 2 bag directory in sqlite3
# or MCAP storage), in time order, as one sequence. topic: null takes the bag's one PointCloud2 topic.
# poses: KITTI 12-number rows, one per message (pose of each frame in the first one's frame); null
# estimates them by chained ICP, as for a folder.
defaults:
  - _base
  - _self_

name: rosbag
path: ???
topic: null
poses: null
source:
  _target_: datamodules.scans.rosbag.RosbagSequence
  _partial_: true
  topic: ${..topic}
  intensity_field: null   # the PointCloud2 field read as intensity; null: intensity, else reflectivity
  poses: ${..poses}
  sensor: ${sensor.name}
  cache_dir: ${paths.cache_dir}
  _convert_: all
  deskew: false   # undo the motion within each raw sweep (datamodules/scans/sweep.py)
  icp:
    method: point_to_plane  # or gicp
    voxel: 0.2
    max_distances: [1.0, 0.4]
    iterations: 50
    window: 4     # also register frames up to 4 apart and optimise the poses jointly; 1: chained only
    block: 50     # frames per pose graph
sequence_arg: path
# One bag, one sequence: frames split by span (fractions) for training, as data=folder; zoo.eval, zoo.align
# and zoo.register evaluate the whole bag.
sequences:
  train: [{id: "${....path}", span: [0.0, 0.5]}]
  val: [{id: "${....path}", span: [0.5, 0.75]}]
  test: [{id: "${....path}", span: [0.75, 1.0]}]
