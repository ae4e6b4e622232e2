# @package _global_
# For a single-source data config (data=synthetic|folder|kitti), not data=mix.
# The ablation of the paper's Table I: depth only, intensity only, both (one extraction serves all three).
# python -m zoo.train -m experiment=ablation   (needs -m: without it the sweep is ignored and one default run trains)
defaults:
  - sampled   # the recipe it was measured with: random negative pairs, 3000 steps of 32 items
data:
  patch:
    scales: [1.0]  # the paper's patch: the 1.6 m cube alone
hydra:
  sweeper:
    params:
      data.channels: "[depth],[intensity],[depth,intensity]"
