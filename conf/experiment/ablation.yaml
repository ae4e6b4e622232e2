# @package _global_
# The ablation of the paper's Table I: depth only, intensity only, both (one extraction serves all three).
# python -m zoo.train -m experiment=ablation
hydra:
  sweeper:
    params:
      data.channels: "[depth],[intensity],[depth,intensity]"
