defaults:
  - _self_
  - paths: default
  - hydra: default

ckpt: ???
format: torchscript
out: null   # where the graphs go; default: the run directory
hydra:
  help:
    header: |-
      python -m zoo.export ckpt=RUN format=torchscript|onnx [out=DIR]
      ckpt: a .ckpt, a run directory or a multirun directory with one run. ONNX needs `pip install '.[export]'`.
