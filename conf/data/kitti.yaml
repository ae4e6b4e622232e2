# KITTI odometry (sequences/XX, poses/XX.txt, calib.txt) or tracking (velodyne/XXXX, oxts/XXXX.txt) layout.
# Splits follow the paper on KITTI tracking: sequences 0-9 for training, 10-19 for testing.
defaults:
  - _base
  - _self_

name: kitti
root: ???
layout: auto
source:
  _target_: datamodules.scans.kitti.KittiSequence
  _partial_: true
  root: ${..root}
  layout: ${..layout}
  sensor: ${sensor.name}
  deskew: false   # undo the motion within each raw sweep (datamodules/scans/sweep.py)
sequence_arg: sequence
sequences:
  train: [0, 1, 2, 3, 4, 5, 6, 7, 8]
  val: [9]
  test: [10, 11, 12, 13, 14, 15, 16, 17, 18, 19]
