defaults:
  - _self_
  - sensor: hdl64e
  - data: synthetic
  - paths: default
  - hydra: default

ckpts: []
handcrafted: [fpfh]                # FPFH + RANSAC: the baseline
radius: ${data.patch.cube_size}   # handcrafted neighbourhood radius
keypoint_radius: 0.5              # uniform-sampling leaf on the whole scan (m), as zoo.match
min_height: 0.5                   # keypoints at least this high above the ground (m; 0: the ground too), as zoo.match
max_pairs: null                   # stop after this many pairs
yaw: false                        # turn scan b of each pair by a random yaw about its sensor's z axis
seed: 0                           # of those yaws
registration:
  min_distance: 10.0   # m between the sensor positions of a pair
  mutual: true         # keep a match only if each side is among the other's top_k best
  top_k: 1             # matches per source keypoint
  exact: null          # true: all pairs through a learned metric (minutes a pair); false: candidates; null: as the model
  turns: 4             # scene-frame models: quarter turns of b's patch frame tried (4: any heading)
  icp: true            # refine RANSAC's motion with point-to-plane ICP
  icp_voxel: 0.3
  icp_distance: 1.0
  max_rte: 2.0         # success: RTE < 2 m and RRE < 5 deg
  max_rre: 5.0
ransac:
  threshold: 0.6       # inlier distance (m): keypoints of scans 10 m apart are ~1 sampling leaf apart
  iterations: 100000
  confidence: 0.999
  seed: 0
  edge_length: 0.9     # Open3D's edge-length checker, as in its global registration; null: off
  distance_check: true # Open3D's distance checker at the threshold
hydra:
  help:
    header: |-
      python -m zoo.register ckpts=[PATH,...] handcrafted=[fpfh] data=... [registration.min_distance=10]
      Whole-scan registration of test-sequence scan pairs at least min_distance apart, every method on the
      same pairs and keypoints. Simulated sequences need enough frames: data.source.frames=30.
