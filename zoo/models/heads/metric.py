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

    def _projections(self, a: torch.Tensor, b: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The first layer's share of each side: W_a a + c and W_b b."""
        first = self.classifier[0]
        w_a, w_b = first.weight[:, : self.descriptor_size], first.weight[:, self.descriptor_size:]
        return F.linear(a, w_a, first.bias), F.linear(b, w_b)

    def _rest(self, hidden: torch.Tensor) -> torch.Tensor:
        """Logit differences from the first layer's pre-activations (ReLU applied in place)."""
        logits = self.classifier[2:](hidden.relu_())
        return logits[:, 1] - logits[:, 0]

    def pairwise(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        pa, pb = self._projections(a, b)
        return self._rest((pa[:, None] + pb[None]).flatten(0, 1)).view(len(a), len(b))

    def pair_scores(self, a: torch.Tensor, b: torch.Tensor, ia: torch.Tensor, ib: torch.Tensor,
                    block: int = 16384) -> torch.Tensor:
        pa, pb = self._projections(a, b)  # each side once; the pairs in blocks, bounding the hidden layer's memory
        return torch.cat([self._rest(pa[i] + pb[j]) for i, j in zip(ia.split(block), ib.split(block))]
                         + [pa.new_zeros(0)])

    def loss(self, a: torch.Tensor, b: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
        return F.cross_entropy(self.logits(a, b), labels.long())
