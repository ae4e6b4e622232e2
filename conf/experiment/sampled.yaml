# @package _global_
# The sampled recipe: random negative pairs (each training item a positive and a negative pair), 3000 steps
# of 32 items, hard negatives mined among every patch of the batch (docs/results.md compares it).
# For a single-source data config (data=synthetic|folder|kitti); with data=mix set
# data.parts.<part>.negatives=sampled per part and data.batch_size=32.
# python -m zoo.train experiment=sampled [backbone=... head=... 'data.patch.scales=[1]' ...]
data:
  negatives: sampled
  batch_size: 32
trainer:
  max_steps: 3000
  val_check_interval: 500
mining:
  candidates: all
