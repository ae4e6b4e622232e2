# The built-in simulator (the default): every sequence is a seed; splits use disjoint seeds.
defaults:
  - _base
  - _self_

name: synthetic
source:
  _target_: datamodules.scans.synthetic.sequence.SyntheticSequence
  _partial_: true
  sensor: ${sensor}
  _convert_: all
  frames: 20
  rate_hz: 10.0
  motion_distortion: false   # fire each column from the pose at its time in the sweep (raw, not de-skewed)
  scene:
    road_half_width: [3.5, 7.0]
    sidewalk_width: [2.0, 5.0]
    curb_height: [0.10, 0.18]
    building_height: [5.0, 22.0]
    building_share: 0.65
    parked_car_share: 0.55
    tree_spacing: [8.0, 20.0]
    light_spacing: [20.0, 35.0]
    moving_cars: 2
    margin: 60.0
    foliage_scatter: 0.0     # mean depth (m) returns penetrate tree crowns (bushes: half)
  trajectory:
    speed: [6.0, 10.0]
    weave: [0.0, 0.5]
    weave_period: [5.0, 15.0]
    tilt_deg: [0.0, 0.5]
sequence_arg: seed
sequences:
  train: [0, 1, 2, 3, 4, 5]
  val: [1000]
  test: [2000, 2001]
