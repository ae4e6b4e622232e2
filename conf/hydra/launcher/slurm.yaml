# Sweeps on a SLURM cluster through submitit: pip install -e '.[cluster]', then
#   python -m zoo.train -m hydra/launcher=slurm hydra.launcher.partition=gpu backbone=densenet,resnet8
# One SLURM job per run; a job's tasks are Lightning's DDP processes (one per GPU), which Lightning's
# SLURM environment picks up, so `trainer=ddp trainer.accelerator=gpu trainer.devices=G trainer.num_nodes=N`
# trains on N nodes x G GPUs. `hydra/launcher=submitit_local` runs the same sweep as local processes.
defaults:
  - submitit_slurm

partition: null               # the cluster's partition (queue)
nodes: ${trainer.num_nodes}
tasks_per_node: ${trainer.devices}
gpus_per_node: ${trainer.devices}   # set 0 (hydra.launcher.gpus_per_node=0) for CPU-only DDP with gloo
cpus_per_task: 8              # extraction and DataLoader workers of each process
mem_gb: 64
timeout_min: 240
array_parallelism: 16         # runs of the sweep at once
