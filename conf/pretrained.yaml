defaults:
  - _self_
  - paths: default
  - hydra: default

add: null          # a run directory (or .ckpt inside one) to ship; null: list the zoo
name: null         # the shipped model's name (pretrained:NAME)
summary: null      # one line: the model and its recipe
licence: null      # of the training data; null: the simulator's (MIT) for data=synthetic, else required
fpr95: null        # figures measured beside the run's simulated test (zoo.eval on real scans), fractions
fp16: true         # store floating-point weights in float16 (half the bytes)
hydra:
  help:
    header: |-
      python -m zoo.pretrained                       the shipped models' cards, as a table
      python -m zoo.pretrained add=RUN name=NAME summary="..." ['fpr95={real_hdl64e_drive: 0.0094}']
        adds a trained run (its checkpoints/best.ckpt, metrics.json, provenance.json) to zoo/weights/
