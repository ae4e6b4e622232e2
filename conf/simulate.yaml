defaults:
  - _self_
  - sensor: hdl64e
  - data: synthetic
  - paths: default
  - hydra: default

out: ???
frames: 20
seed: 0
sequence: "00"
hydra:
  help:
    header: |-
      python -m zoo.simulate out=DIR sensor=hdl64e frames=N seed=S
      Writes one simulated sequence in KITTI odometry layout (velodyne/*.bin, calib.txt, poses/XX.txt).
