"""Descriptor backbones, by name in `zoo.registry.BACKBONES`. Each splits into a `trunk` and its `last`
conv layer, so the hinge head can replace the last conv with fully connected layers (as the paper does)."""
from zoo.registry import import_submodules

import_submodules(__name__, __path__)
