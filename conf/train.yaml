# _self_ first, experiment last: an experiment overrides everything here and in the groups.
defaults:
  - _self_
  - sensor: hdl64e
  - data: synthetic
  - backbone: densenet
  - head: metric
  - trainer: cpu
  - logger: tensorboard
  - callbacks: default
  - paths: default
  - hydra: default
  - experiment: null

seed: 0
ckpt_path: null     # resume from this checkpoint
test: true          # test the best checkpoint on the fixed test pairs after fitting
compile: true       # torch.compile the backbone's trunk for the training steps: ~20 s once, then DenseNet steps
                    # 1.2-1.4x faster on a CPU (zoo/models/module.py compile_training; MatchNet, which it slows,
                    # stays eager); false: eager
keep_freed_memory: true  # glibc's malloc reuses freed memory instead of mapping large blocks afresh each step
                         # (zoo/cli/allocator.py): steps ~1.2x faster on a 2-core CPU; false: the C library's default
                         # (set for the process: later jobs of a one-process multirun keep a true)
optimizer:
  _target_: torch.optim.Adam
  _partial_: true
  lr: 1.0e-4
  weight_decay: 5.0e-4   # the paper's L2 regularisation
scheduler:               # per step; null for a constant learning rate (as the paper)
  _target_: torch.optim.lr_scheduler.OneCycleLR
  _partial_: true
  max_lr: 3.0e-3
  total_steps: ${trainer.max_steps}
  pct_start: 0.15
mining:                  # in-batch hard negatives beside the pairs (zoo/models/mining.py); weight 0 = off
  weight: 1.0
  min_distance: 2.0      # other places: another track, and another sequence or this far (m), for the hard and the
                         # in-batch negatives (data.negatives=in_batch); keep in step with data.pairs.negative_min_distance
  candidates: other_side # an a's hard negative among the batch's b, a b's among its a; all: among every patch (4x the pairs scored)
hydra:
  help:
    header: |-
      python -m zoo.train [backbone=densenet|matchnet|resnet8] [head=metric|hinge] [data=...]
        [experiment=paper|sampled|long|wide] (-m experiment=ablation: the ablation's three runs;
        experiment=wide data.patch.frame=scene backbone.stem_stride=2: the pretrained scene model)
      (backbone=towers, a network per cube, needs two or more scales, as the default's [1, 2.5]; head=towers, a
      head per tower, needs backbone=towers)
      The default: one network over the paper's 1.6 m cube and a 4 m cube around each keypoint (data.patch.scales),
      1800 steps of 64 positive pairs with in-batch negatives (conf/trainer/cpu.yaml, data.negatives); experiment=paper
      uses the paper's patch, random pairs and schedule.
