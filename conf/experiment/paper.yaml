# @package _global_
# For a single-source data config (data=synthetic|folder|kitti), not data=mix.
# The paper's schedule: batch 32 of random pairs, 5 epochs over the negatives, Adam lr 1e-4 with L2 5e-4,
# constant rate.
# python -m zoo.train experiment=paper [trainer=gpu]
data:
  negatives: sampled
  batch_size: 32
  patch:
    scales: [1.0]  # the paper's patch: the 1.6 m cube alone
  augment: {dropout: 0.0, range_noise: 0.0, intensity_gain: 0.0, jitter: 0.0}   # the paper has none
trainer:
  max_epochs: 5
  max_steps: -1
  val_check_interval: 0.25
  check_val_every_n_epoch: 1
  limit_val_batches: 1.0
mining:
  weight: 0.0      # the paper trains on its random pairs only
optimizer:
  lr: 1.0e-4
  weight_decay: 5.0e-4
scheduler: null
