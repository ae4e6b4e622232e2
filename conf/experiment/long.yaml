# @package _global_
# The long preset: the default recipe (in-batch negatives, hard negatives among the other side, the trunks
# compiled) for 3600 steps, twice `make train`'s, with a network and a metric head of its own for each of three
# cubes (1.6 m, 2.4 m and 4 m around each keypoint), each tower trained with its own loss, scores summed: an
# ensemble of three single-cube models in one run (zoo/models/backbones/towers.py, zoo/models/heads/towers.py).
# The 4 m cube gives a patch of road the kerbs, cars and walls around it, which tell one patch of road from
# another. Another tower or head per tower: backbone.tower.name=..., head.head.name=hinge. For a
# single-source data config (data=synthetic|folder|kitti), not data=mix.
# python -m zoo.train experiment=long
defaults:
  - override /backbone: towers
  - override /head: towers
data:
  patch:
    scales: [1.0, 1.5, 2.5]
trainer:
  max_steps: 3600
  val_check_interval: 900
