defaults:
  - _self_
  - sensor: hdl64e
  - data: synthetic
  - paths: default
  - hydra: default

ckpts: []
handcrafted: [fpfh, shot, 3dsc]
radius: ${data.patch.cube_size}   # handcrafted neighbourhood radius: the patches' neighbourhood size
gap: 1                # scan t is aligned with scan t + gap (1: consecutive scans, as in the paper)
stride: 5             # a pair starts every `stride` frames
max_objects: null     # stop after this many objects (all methods see the same ones)
keypoint_radius: 0.2  # uniform-sampling leaf (m) on each object's points
plots: 4              # before / after figures of the first objects, for the method with the lowest raw t_e
objects:
  source: auto        # ids (simulator instances) | clusters (ground plane + DBSCAN) | auto: ids where scans have them
  classes: [car, pole, sign, tree, bush, wall]   # simulator classes taken as objects
  min_points: 150     # size gate, both scans (the paper's objects: 199-1,517 points)
  max_points: 4000
  ground_distance: 0.2    # segment_plane inlier distance (m)
  ground_iterations: 1000
  voxel: 0.15         # DBSCAN runs on one point per voxel of this size (m)
  eps: 0.5            # DBSCAN neighbourhood (m)
  min_voxels: 3       # DBSCAN core size
  overlap_radius: 0.2 # a moved point overlaps the other scan within this distance (m)
  min_overlap: 0.5    # static: this share of each side's points overlaps the other side
ransac:
  threshold: 0.3      # inlier distance (m)
  iterations: 100000
  confidence: 0.999
  seed: 0
  edge_length: null   # Open3D's edge-length checker (its default 0.9); null: off
  distance_check: false  # Open3D's distance checker at the threshold
hydra:
  help:
    header: |-
      python -m zoo.align ckpts=[PATH,...] handcrafted=[fpfh,shot,3dsc] data=... sensor=...
      Static objects of scans t and t+gap of the data config's test sequences (a folder or bag: all its frames),
      aligned from descriptor correspondences: the paper's Tables II and III.
