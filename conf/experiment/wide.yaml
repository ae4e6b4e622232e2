# @package _global_
# The wide-baseline recipe, for registering scans taken metres apart: patches in the surface frame (oriented by
# the local surface, not by the bearing from the sensor nor by its heading: datamodules/frames.py); tracks over
# frames at least 4 m apart (positives seen from 4 to ~13 m apart: data.tracks.min_baseline; adding consecutive
# frames, [0, 4], keeps short baselines better but lets matches of the sensor's own ring pattern pull registration
# to the identity), on simulated drives of 30 frames; batches of places with near misses among the in-batch negatives
# (datamodules/batching.py), which the mining then counts from 1 m; validation and test pairs with near-miss
# negatives 1-4 m away. Otherwise the default recipe (network, cubes, steps).
# python -m zoo.train experiment=wide
data:
  source:
    frames: 30
  patch:
    frame: surface
  tracks:
    frames: 4
    min_baseline: [4.0]
    stride: 3
  neighbours: 4
  pairs:
    negative_min_distance: 1.0
    negative_max_distance: 4.0
mining:
  min_distance: 1.0
