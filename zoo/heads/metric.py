"""Learned metric (the paper's): concat(a, b) -> fc 1024-512-512-256-2, softmax cross-entropy.
Score = P(match)."""
from __future__ import annotations

import torch
from torch.nn import functional as F

from zoo.heads.base import Head, mlp


class MetricHead(Head):
    uses_last_conv = True

    def __init__(self, descriptor_size: int, trunk_size: int, hidden: list[int] = (1024, 512, 512, 256)):
        super().__init__()
        self.descriptor_size = descriptor_size
        self.classifier = mlp([2 * descriptor_size, *hidden, 2])

    def embed(self, features: torch.Tensor) -> torch.Tensor:
        return features.flatten(1)

    def logits(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        return self.classifier(torch.cat([a, b], dim=1))

    def score(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        return self.logits(a, b).softmax(dim=1)[:, 1]

    def loss(self, a: torch.Tensor, b: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
        return F.cross_entropy(self.logits(a, b), labels.long())
