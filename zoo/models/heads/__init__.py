"""Heads turn backbone features into descriptors and descriptor pairs into scores and a loss, by name in
`zoo.registry.HEADS`.

Every head exposes `embed(features)`, `score(a, b)` (aligned rows, higher = more alike),
`pairwise(a, b)` (all pairs of two blocks) and `loss(a, b, labels)`, so evaluation and matching never
need to know which head a model has.
"""
from zoo.registry import import_submodules

import_submodules(__name__, __path__)
