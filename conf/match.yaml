defaults:
  - _self_
  - paths: default
  - hydra: default

a: ???
b: ???
a_index: 0
b_index: 0
topic: null             # a bag's PointCloud2 topic; null: its only one
intensity_field: null   # a bag's field read as intensity; null: intensity, else reflectivity (Ouster: reflectivity)
model: null             # a shipped model by name (python -m zoo.pretrained); null: the default one
ckpt: null              # or a trained run directory / .ckpt (zoo.train)
handcrafted: null       # or a handcrafted baseline: fpfh | shot | 3dsc
radius: 1.6             # the handcrafted neighbourhood radius (m)
keypoints:              # the descriptor's keypoint sampling where set (null: as it was trained)
  radius: 0.5           # uniform-sampling leaf (m): denser than training's 1 m, so both scans have keypoints near
                        # each other's; 1.0-1.5 for fewer keypoints and faster describing
  min_points: null      # fewest scan points in a keypoint's cube
  min_height: 0.5       # m above the ground (0: keep the ground): ground patches look alike at the same range
                        # from every sensor, and their matches pull RANSAC towards the identity
inference:              # how a learned model's network runs (null: this machine's fastest, Descriptor.load)
  precision: null       # bf16 | fp32
  backend: null         # torch | onnxruntime
  workers: null         # threads embedding patches side by side
  batch: null           # patches per network call
  compile: false        # torch.compile (seconds once)
truth: null             # a 4x4 file (b's frame -> a's) to report the errors against
out: ${paths.output_dir}
min_inliers: 12         # fewer RANSAC inliers: not trusted
min_fitness: 0.3        # a lower ICP fitness (share of b's points within icp_distance of a's): not trusted
registration:
  mutual: true          # keep a match only if each side is among the other's top_k best
  top_k: 1
  exact: null           # true: all pairs through a learned metric (minutes); false: candidates; null: the model's way
  turns: 4              # scene-frame models: quarter turns of b's patch frame tried (4: any heading)
  icp: true             # refine RANSAC's motion with point-to-plane ICP on the full scans
  icp_voxel: 0.3
  icp_distance: 1.0
  max_rte: 2.0          # with truth=: correct below this translation error (m) ...
  max_rre: 5.0          # ... and this rotation error (deg), as zoo.register counts
ransac:
  threshold: 0.6        # inlier distance (m): about the keypoint sampling leaf
  iterations: 100000
  confidence: 0.999
  seed: 0
  edge_length: 0.9      # Open3D's edge-length checker; null: off
  distance_check: true
hydra:
  help:
    header: |-
      python -m zoo.match a=FILE b=FILE [model=NAME | ckpt=RUN | handcrafted=fpfh] [out=DIR] [truth=FILE]
      Registers scan b onto scan a: describe both, match, correspondence RANSAC, point-to-plane ICP on the full
      scans. A and b: frame files (.bin .pcd .ply .las .laz), folders of them or ROS bags (a .bag file, a ROS 2
      bag directory); a_index / b_index pick a folder's or bag's frame, topic a bag's PointCloud2 topic.
      Writes transform.txt (4x4, maps b's points into a's frame), matches.csv, report.md, metrics.json and
      alignment.png / matches.png; exits 1 with one line, the report still written, when the result is not
      to be trusted (too few inliers or a low ICP fitness). inference.precision|batch|workers|compile|backend:
      how a learned model's network runs (default: this CPU's fastest).
