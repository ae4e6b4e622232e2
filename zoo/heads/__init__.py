"""Heads turn backbone features into descriptors and descriptor pairs into scores and a loss.

Every head exposes `embed(features)`, `score(a, b)` (higher = more alike) and `loss(a, b, labels)`,
so evaluation and matching never need to know which head a model has.
"""
