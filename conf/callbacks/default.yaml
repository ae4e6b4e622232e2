model_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: best
  monitor: val/fpr95
  mode: min
  save_top_k: 1
  enable_version_counter: false
  auto_insert_metric_name: false
last_checkpoint:     # the newest weights, at every validation (ModelCheckpoint's save_last would write them only with a new best)
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: last
  save_top_k: 1
  enable_version_counter: false
  auto_insert_metric_name: false
lr_monitor:
  _target_: lightning.pytorch.callbacks.LearningRateMonitor
  logging_interval: step
progress_bar:
  _target_: zoo.models.progress.StepProgressBar
  refresh_rate: 20
step_times:          # median step and the share of time between steps (metrics.json: train/step_median_s, ...)
  _target_: zoo.models.step_times.StepTimes
