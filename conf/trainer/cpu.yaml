_target_: lightning.pytorch.Trainer
accelerator: cpu
devices: 1
num_nodes: 1
precision: ${cpu_precision:}   # bf16-mixed on CPUs with bfloat16 units, else 32-true
max_epochs: -1   # max_steps bounds training (in_batch: an epoch is one pass over the positives, ~1400 steps)
max_steps: 1800  # of 64 positive pairs each (docs/results.md: what make train takes)
limit_train_batches: 1.0
limit_val_batches: 20
limit_test_batches: 1.0   # of the batches of test patches (each described once); pairs of two described ones scored
val_check_interval: 900
check_val_every_n_epoch: null   # validate every val_check_interval steps, across epochs
log_every_n_steps: 20
default_root_dir: ${paths.output_dir}
enable_model_summary: true
