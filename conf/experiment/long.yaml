# @package _global_
# The long preset: the default recipe with a network and a metric head of its own for each of two cubes
# (1.6 m and 2.4 m around each keypoint), each tower trained with its own loss, scores summed: an ensemble
# of two single-cube models in one run (zoo/backbones/towers.py, zoo/heads/towers.py). The default's 3000
# steps, ~1 h of training on a 2-core AMD EPYC (~0.8 steps/s; `make train` 32 min there), plus extraction
# of a cache that holds both cubes and the test. Another tower or head per tower: backbone.tower.name=...,
# head.head.name=hinge. For a single-source data config (data=synthetic|folder|kitti), not data=mix.
# python -m zoo.train experiment=long
defaults:
  - override /backbone: towers
  - override /head: towers
data:
  patch:
    scales: [1.0, 1.5]
