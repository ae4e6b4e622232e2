# Several sources in one run (datamodules/mix.py): each part is a whole data config of its own, cached
# on its own; training items are drawn from part p with probability weight_p / sum of weights; validation
# and test sets are the parts' sets together. All parts must cut the same patches.
#   python -m zoo.train data=mix data.parts.real.root=DIR [data.parts.real.poses=FILE] [data.weights.real=2]
#   more parts: +data@data.parts.NAME=kitti|folder|synthetic data.parts.NAME.root=... (weight 1 unless set)
#   fewer: ~data.parts.NAME ~data.weights.NAME
defaults:
  - synthetic@parts.sim
  - folder@parts.real
  - _self_

_target_: datamodules.mix.MixDataModule
_convert_: all
name: mix
batch_size: 64        # these five apply to the mix; the parts' own loader settings are unused (random pairs:
                      # data.parts.<part>.negatives=sampled for every part and batch_size 32)
eval_batch_size: 256
num_workers: 2
worker_nice: 10       # datamodules/workers.py
weights:
  sim: 1.0
  real: 1.0
