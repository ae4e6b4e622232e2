# @package _global_
# The long preset: the default recipe with 3x the simulated training sequences and 4x the steps, about
# an hour on a 2-core CPU (DenseNet + metric, ~4 steps/s with augmentation and mining) including extraction,
# within a 2 h budget; validation every 1000 steps. For the simulator only (data=synthetic, the default:
# its sequences are simulator seeds): python -m zoo.train experiment=long
data:
  sequences:
    train: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17]
    val: [1000, 1001]
trainer:
  max_epochs: -1
  max_steps: 12000
  val_check_interval: 1000
