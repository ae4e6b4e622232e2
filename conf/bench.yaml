# python -m zoo.bench suites=[simulator,icp]
defaults:
  - sensor: hdl64e
  - data: synthetic
  - paths: default
  - hydra: default
  - _self_

suites: [simulator, icp]
simulator:
  frames: 30
  seed: 0
icp:
  frames: 20
  seed: 0
  methods: [point_to_plane, gicp]
  # A real recording without poses (skipped where absent): overlap of frame t and t+gap after ICP.
  real_root: ${paths.root_dir}/../shared/data/real/hdl64e_drive_pcd
  gap: 4
  radius: 0.2
