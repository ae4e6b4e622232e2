# callbacks=swa: the default callbacks and stochastic weight averaging (zoo/models/averaging.py): validation,
# checkpoints and the test use the mean of the weights over the last `share` of the steps.
defaults:
  - default
  - _self_

weight_averaging:
  _target_: zoo.models.averaging.WeightAverage
  share: 0.5          # of the training steps
