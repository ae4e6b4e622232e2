_target_: lightning.pytorch.Trainer
accelerator: cpu
devices: 1
num_nodes: 1
precision: ${cpu_precision:}   # bf16-mixed on CPUs with bfloat16 units, else 32-true
max_epochs: 1
max_steps: 3000   # 32 items = 64 pairs each: ~30 min in all on a 2-core AMD EPYC (the 1.6 m cube alone: ~13 on a Xeon)
limit_train_batches: 1.0
limit_val_batches: 20
limit_test_batches: 1.0   # of the batches of test patches (each described once); pairs of two described ones scored
val_check_interval: 500
log_every_n_steps: 20
default_root_dir: ${paths.output_dir}
enable_model_summary: true
