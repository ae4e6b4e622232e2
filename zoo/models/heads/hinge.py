"""Hinge embedding (the paper's "H.E. loss"): the backbone's last conv is replaced by fully connected
layers whose output is the descriptor; the loss is the hinge embedding loss on the Euclidean distance
(d for matches, max(0, margin - d) otherwise). Score = -distance."""
from __future__ import annotations

import torch
from torch.nn import functional as F

from zoo.models.heads.base import Head, mlp
from zoo.registry import HEADS


@HEADS.register("hinge")
class HingeHead(Head):
    uses_last_conv = False
    distance_score = True
    score_text = "minus Euclidean distance"

    def __init__(self, descriptor_size: int, trunk_size: int, hidden: list[int] = (512,), dim: int = 256,
                 margin: float = 1.0):
        super().__init__()
        self.descriptor_size, self.margin = dim, margin
        self.fc = mlp([trunk_size, *hidden, dim])

    def embed(self, features: torch.Tensor) -> torch.Tensor:
        return self.fc(features.flatten(1))

    def score(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        return -torch.linalg.vector_norm(a - b, dim=1)

    def pairwise(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        return -torch.cdist(a.float(), b.float())  # fp32: minus the distance of all pairs

    def loss(self, a: torch.Tensor, b: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
        distance = torch.linalg.vector_norm(a - b, dim=1)
        return F.hinge_embedding_loss(distance, 2 * labels.float() - 1, margin=self.margin)
