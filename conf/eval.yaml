defaults:
  - _self_
  - sensor: hdl64e
  - data: synthetic
  - paths: default
  - hydra: default

ckpts: []
handcrafted: [fpfh, shot, 3dsc]
radius: ${data.patch.cube_size}   # handcrafted neighbourhood radius: the patches' neighbourhood size
max_pairs: null                   # score only the first N fixed test pairs (they are in random order)
surfaces:                         # false positives counted apart for pairs of two keypoints on horizontal surfaces
  normal_radius: 0.5              # normals from the 30 nearest scan points within this (m) (zoo/evaluation/observations.py)
  min_up: 0.9                     # horizontal: |normal . sensor z| above this (within ~26 degrees of up)
hydra:
  help:
    header: |-
      python -m zoo.eval ckpts=[PATH,...] handcrafted=[fpfh,shot,3dsc] data=...
      ckpts: checkpoint files or run / multirun directories (their checkpoints/best.ckpt are collected); an entry
      that is a list, ckpts=[[RUN_A,RUN_B]], is one ensemble of them (zoo/descriptors/ensemble.py: scores summed).
