# Shared by every data config (included by synthetic.yaml, kitti.yaml, folder.yaml): the DataModule and
# the extraction settings. Anything here that changes extracted content changes the cache directory.
_target_: datamodules.datamodule.PatchPairDataModule
_convert_: all
cache_dir: ${paths.cache_dir}
channels: [depth, intensity]     # ablation: [depth] or [intensity]
negatives: in_batch   # in_batch: training items are positive pairs, the model pairs patches of other items as
                      # negatives; sampled: each item a positive and a random negative pair (datasets.TrainPairs)
batch_size: 64        # training items: 128 patches a step (data.negatives=sampled: 32 give as many)
neighbours: 0         # in_batch: batches of batch_size/neighbours places, each with neighbours pairs within
neighbour_radius: 4.0 # this (m), so near misses are among the negatives (datamodules/batching.py); 0: random batches
eval_batch_size: 256  # validation pairs / test patches (each described once)
num_workers: 2         # DataLoader worker processes
worker_nice: 10        # their priority below training's, so they fill its idle time (datamodules/workers.py); 0: the same
extract_workers: null  # processes extracting sequences at once; null: the cores (shared by a node's DDP ranks)
storage: sparse        # cache patches as their occupied voxels (~5x smaller) or dense (datamodules/storage.py)
keypoints:
  radius: 1.0          # uniform-sampling leaf (m)
  min_points: 100      # drop keypoints whose cube holds fewer points
  min_height: 0.0      # m: drop keypoints lower above the ground (the lowest return within 2 m); 0: keep all
tracks:
  frames: 5            # a keypoint must be tracked through this many frames
  radius: 0.2          # nearest-point gate (m) of training tracks; any two observations agree within it
  eval_radius: 0.1     # the gate of validation and test tracks: labels 99.5 % right (tracks.py)
  stride: 5            # a new tracking window every `stride` frames
  min_baseline: [0.0]  # m between the sensors of a window's frames, windows for each; 0: consecutive (the paper)
patch:
  cube_size: 1.6       # edge of the cube (m), the paper's neighbourhood radius
  resolution: 64
  frame: view          # view | sensor | surface | scene (datamodules/frames.py)
  grid_factor: 1.0     # pre-aggregation cells per patch voxel and axis (finer = closer to exact); 0 = exact
  scales: [1.0, 2.5]   # cube edges as multiples of cube_size, (depth, intensity) each: the paper's 1.6 m and a 4 m cube
augment:               # training patches only, at load time (datamodules/augment.py); all 0 = off
  dropout: 0.3         # up to this share of occupied voxels emptied
  range_noise: 0.02    # depth noise std (m)
  intensity_gain: 0.2  # intensities scaled by a gain in [1 - g, 1 + g]
  jitter: 0.05         # keypoint moved by up to this (m) along each patch axis
pairs:
  neg_per_pos: 6
  negative_min_distance: 2.0
  negative_max_distance: null  # m: negatives are near misses of one sequence, min to max apart; null: random places
  test_pairs: 100000
  val_pairs: 10000
  seed: 0
