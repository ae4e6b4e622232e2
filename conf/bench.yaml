defaults:
  - _self_
  - sensor: hdl64e
  - data: synthetic
  - paths: default
  - hydra: default

suites: [simulator, icp, patches, models, handcrafted, api, matching, inference, tables, cache, realism]
simulator:
  frames: 30
  seed: 0
icp:
  frames: 20
  seed: 0
  methods: [point_to_plane, gicp]
  window: 4   # refined over this many frames vs chained; errors and overlap across it
  # A real recording without poses (skipped where absent): overlap of frame t and t+window after ICP.
  real_root: ${paths.root_dir}/../shared/data/real/hdl64e_drive_pcd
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
  backbones: [densenet, matchnet, resnet8]   # zoo.registry.BACKBONES (of one scale: not towers)
  heads: [metric, hinge]                     # zoo.registry.HEADS (not towers: it needs backbone=towers)
  batch_size: 64   # training items of the default's in-batch negatives: positive pairs
  steps: 10
  embed_batch: 512
  bf16: true      # autocast where the CPU has bfloat16 units, as the cpu trainer does
handcrafted:
  scan: ${patches.scan}
  keypoint_radius: 1.0
  keypoints: 500
  methods: [fpfh, shot, 3dsc]
  radii: [0.4, 0.8, 1.6, 3.2]
api:
  # Descriptor.describe on ~10k keypoints of a real HDL-64E scan, and Descriptor.match of N x N keypoints.
  scan: ${patches.scan}
  keypoint_radius: 0.3
  keypoints: 10000
  match_size: 1000
  whole_scan: 0.4     # and describe of every keypoint of a uniform sampling this fine (m)
  compile: false      # torch.compile the network (zoo.descriptors.inference)
  backend: null       # torch | onnxruntime; null: the model's fastest here (zoo.descriptors.inference)
  ckpt: null          # a trained checkpoint or run; null: an untrained backbone + head (speed only)
  backbone: densenet
  head: metric
  repeats: 3
matching:
  # Descriptor.match of two whole scans by candidates against exact all-pairs matching (zoo/benchmarks/matching.py).
  scans:                # two frames of a real drive (simulated ones where absent)
    - ${paths.root_dir}/../shared/data/real/hdl64e_drive_pcd/0000000000.pcd
    - ${paths.root_dir}/../shared/data/real/hdl64e_drive_pcd/0000000002.pcd
  keypoint_radius: 0.3
  keypoints: 10000      # per scan
  ckpt: pretrained:default
  candidates: [4, 8, 16]
  exact_size: 1500      # keypoints per scan of the exact all-pairs reference
  euclidean: pretrained:hinge   # a Euclidean model's exact matching beside; null: none
  repeats: 3
inference:
  # The inference graph lever by lever (zoo/descriptors/inference.py) on random patches, FLOPs and share of the matmul peak;
  # with a checkpoint also FPR95 on the fixed test pairs of `data` by embedding path.
  backbones: ${models.backbones}  # names, or configs with options: [{name: densenet, stem_stride: 2}]
  heads: ${models.heads}
  patches: 4096
  batch: null       # patches per network call; null: this machine's plan (zoo.descriptors.inference.inference_plan)
  workers: null     # single-threaded workers of the workers step; null: one per thread
  compile: true     # also time torch.compile (a few seconds to compile each model)
  onnxruntime: true # also time ONNX Runtime fp32 and int8 (needs the export extra: pip install '.[export]')
  repeats: 3
  ckpt: null        # a trained checkpoint or run of `data` for the FPR95 check
tables:
  # The paper's Tables IV and V and matching times (zoo/benchmarks/tables.py), writes tables.png.
  scan: ${patches.scan}
  sampling: 0.4                          # Table IV keypoints, the whole-scan figure and the matching table
  radii: [0.4, 0.8, 1.6, 3.2, 6.4]       # Table IV: neighbourhood radius = cube edge (m)
  radius: 3.2                            # Table V
  samplings: [3.2, 1.6, 0.8, 0.4, 0.2, 0.1, 0.05]
  ckpts: []                              # trained checkpoints; empty: untrained backbones x heads below
  backbones: ${models.backbones}
  heads: ${models.heads}
  handcrafted: [fpfh, shot, 3dsc]
  compile: false                         # torch.compile the learned networks (zoo.descriptors.inference)
  cap_s: 120                             # cells predicted above this are extrapolated from pilots
  pilot: 256                             # keypoints of the pilots (p and 2p)
  match_size: 1000                       # and an N x N matching column
  out_dir: ${paths.output_dir}
cache:
  # Bytes per patch dense vs sparse on `data`'s training split, the full-KITTI cache size, loader vs training rate.
  batches: 200      # DataLoader batches timed per storage
  train_steps: 10   # training steps timed (DenseNet + metric)
realism:
  # Simulated vs real statistics (skipped where the recording is absent); variants override data.source.
  real_root: ${paths.root_dir}/../shared/data/real/hdl64e_drive_pcd
  sensor: ${sensor.name}
  frames: 10
  seed: 0
  out_dir: ${paths.output_dir}
  variants:
    default: {}
    raw: {motion_distortion: true, scene: {foliage_scatter: 0.25}}   # raw sweeps, scattering foliage
hydra:
  help:
    header: |-
      python -m zoo.bench suites=[simulator,icp,patches,models,handcrafted,api,matching,inference,tables,cache,realism]
