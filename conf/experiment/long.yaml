# @package _global_
# The long preset: the default recipe with a network and a metric head of its own for each of two cubes
# (1.6 m and 2.4 m around each keypoint), each tower trained with its own loss, scores summed: an ensemble
# of two single-cube models in one run (zoo/backbones/towers.py, zoo/heads/towers.py). About an hour on a
# 2-core CPU including the test (3000 steps, ~0.9 steps/s), within a 2 h budget; its cache holds both cubes.
# For a single-source data config (data=synthetic|folder|kitti), not data=mix.
# python -m zoo.train experiment=long
defaults:
  - override /backbone: towers
  - override /head: towers
data:
  patch:
    scales: [1.0, 1.5]
