# python -m zoo.bench suites=[simulator,icp,patches,models,handcrafted]
defaults:
  - sensor: hdl64e
  - data: synthetic
  - paths: default
  - hydra: default
  - _self_

suites: [simulator, icp, patches, models, handcrafted]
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
patches:
  # A real 120k-point HDL-64E frame (a simulated one where absent), ~10k uniformly sampled keypoints.
  scan: ${paths.root_dir}/../shared/data/real/hdl64e_drive_pcd/0000000000.pcd
  keypoint_radius: 0.3
  keypoints: 10000
  cubes: [0.4, 0.8, 1.6, 3.2, 6.4]
  grid_factors: [1.0, 1.5, 2.0]
  repeats: 5
models:
  backbones: [zoo.backbones.densenet.DenseNet, zoo.backbones.matchnet.MatchNet, zoo.backbones.resnet8.ResNet8]
  heads: [zoo.heads.metric.MetricHead, zoo.heads.hinge.HingeHead]
  batch_size: 32
  steps: 10
  embed_batch: 512
  bf16: true      # autocast where the CPU has bfloat16 units, as the cpu trainer does
handcrafted:
  scan: ${patches.scan}
  keypoint_radius: 1.0
  keypoints: 500
  methods: [fpfh, shot, 3dsc]
  radii: [0.4, 0.8, 1.6, 3.2]
