# A folder of .bin / .pcd / .ply / .las / .laz frames in name order (one sequence). poses: KITTI 12-number rows in the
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
sequence_arg: root
# One folder, one sequence: frames split by span (fractions) for training; zoo.eval, zoo.align and
# zoo.register evaluate the whole folder.
# Interpolations here are relative (`${....root}`: this config's root, four levels up from an entry), so
# the config also works as a part of data=mix.
sequences:
  train: [{id: "${....root}", span: [0.0, 0.5]}]
  val: [{id: "${....root}", span: [0.5, 0.75]}]
  test: [{id: "${....root}", span: [0.75, 1.0]}]
