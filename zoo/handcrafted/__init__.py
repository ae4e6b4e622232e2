"""Handcrafted baselines on the same keypoints and radius as the patches, by name in
`zoo.registry.HANDCRAFTED`: FPFH (Open3D), SHOT and 3DSC (written here after PCL's definitions, compiled
and parallel over keypoints). Each is a function `(points (N,3), keypoints (K,3), radius) -> (K, size)`
registered with its `size`; `Descriptor.handcrafted(name, radius=...)` wraps it."""
from zoo.registry import import_submodules

import_submodules(__name__, __path__)
