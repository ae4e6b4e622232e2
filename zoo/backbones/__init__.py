"""Descriptor backbones. Each splits into a `trunk` and its `last` conv layer, so the hinge head can
replace the last conv with fully connected layers (as the paper does)."""
