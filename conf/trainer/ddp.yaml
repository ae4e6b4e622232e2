# Lightning's DDP; on CPU with the gloo backend (`trainer.accelerator=gpu` and nccl on GPUs).
# Several nodes: trainer.num_nodes=N, launched by SLURM (hydra/launcher=slurm) or torchrun.
defaults:
  - cpu
  - _self_
devices: 2
num_nodes: 1
strategy:
  _target_: lightning.pytorch.strategies.DDPStrategy
  process_group_backend: gloo
  timeout:              # how long a rank waits at a barrier (the extraction of a node's share included)
    _target_: datetime.timedelta
    hours: 4
