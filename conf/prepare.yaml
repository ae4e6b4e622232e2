defaults:
  - _self_
  - sensor: hdl64e
  - data: synthetic
  - paths: default
  - hydra: default

sample_pairs: 8   # pairs shown in the report's patch grid
hydra:
  help:
    header: |-
      python -m zoo.prepare data=synthetic|kitti|folder|rosbag ...: extraction only (keypoints, tracks, patches,
      pairs) into the cache, with a report of what was extracted.
