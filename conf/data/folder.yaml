# A folder of .bin / .pcd / .ply frames in name order (one sequence). poses: KITTI 12-number rows in the
# sensor frame (pose of each frame in the first one's frame); null estimates them by chained ICP.
name: folder
root: ???
poses: null
source:
  _target_: datamodules.scans.folder.FolderSequence
  _partial_: true
  _convert_: all
  poses: ${data.poses}
  sensor: ${sensor.name}
  cache_dir: ${paths.cache_dir}
  icp:
    method: point_to_plane  # or gicp
    voxel: 0.2
    max_distances: [1.0, 0.4]
    iterations: 50
sequence_arg: root
sequences:
  train: []
  val: []
  test: ["${data.root}"]
