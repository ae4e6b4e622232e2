# A folder of .bin / .pcd / .ply frames in name order (one sequence). poses: KITTI 12-number rows in the
# sensor frame (pose of each frame in the first one's frame); null estimates them by chained ICP.
defaults:
  - _base
  - _self_

name: folder
root: ???
poses: null
source:
  _target_: datamodules.scans.folder.FolderSequence
  _partial_: true
  poses: ${data.poses}
  sensor: ${sensor.name}
  cache_dir: ${paths.cache_dir}
  _convert_: all
  icp:
    method: point_to_plane  # or gicp
    voxel: 0.2
    max_distances: [1.0, 0.4]
    iterations: 50
sequence_arg: root
# One folder, one sequence: frames split by span (fractions). To evaluate on the whole folder, override
# data.sequences='{train: [], val: [], test: ["${data.root}"]}'.
sequences:
  train: [{id: "${data.root}", span: [0.0, 0.5]}]
  val: [{id: "${data.root}", span: [0.5, 0.75]}]
  test: [{id: "${data.root}", span: [0.75, 1.0]}]
