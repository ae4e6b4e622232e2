"""Learned metric (the paper's): concat(a, b) -> fc 1024-512-512-256-2, softmax cross-entropy.

Score = the logit difference l1 - l0: it ranks pairs as P(match) = sigmoid(l1 - l0) does, without the
probability's saturation at 1.0 (in bf16 from a gap of about 6), which would tie the best matches.
All pairs of two descriptor sets are scored without building their N*M concatenations: the first layer
splits as W [a; b] + c = W_a a + W_b b + c, so each side is projected once and only the sum of two
projections goes through the rest of the network.
"""
from __future__ import annotations

import torch
from torch.nn import functional as F

from datamodules.errors import DataError
from zoo.models.heads.base import Head, mlp
from zoo.registry import HEADS


@HEADS.register("metric")
class MetricHead(Head):
    uses_last_conv = True
    score_text = "logit difference (higher = more alike)"

    def __init__(self, descriptor_size: int, trunk_size: int, hidden: list[int] = (1024, 512, 512, 256)):
        super().__init__()
        if not hidden:
            raise DataError("head.hidden=[]: the metric head needs at least one hidden layer (paper: 1024-512-512-256)")
        self.descriptor_size = descriptor_size
        self.classifier = mlp([2 * descriptor_size, *hidden, 2])

    def embed(self, features: torch.Tensor) -> torch.Tensor:
        return features.flatten(1)

    def logits(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        return self.classifier(torch.cat([a, b], dim=1))

    def score(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        logits = self.logits(a, b)
        return logits[:, 1] - logits[:, 0]

    def pairwise(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        first, rest = self.classifier[0], self.classifier[1:]
        w_a, w_b = first.weight[:, : self.descriptor_size], first.weight[:, self.descriptor_size:]
        hidden = (F.linear(a, w_a, first.bias)[:, None] + F.linear(b, w_b)[None]).relu_().flatten(0, 1)
        logits = rest[1:](hidden)  # rest[0] is the ReLU, applied in place
        return (logits[:, 1] - logits[:, 0]).view(len(a), len(b))

    def loss(self, a: torch.Tensor, b: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
        return F.cross_entropy(self.logits(a, b), labels.long())
