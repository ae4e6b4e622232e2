"""`Head`: the interface shared by the metric and hinge heads."""
from __future__ import annotations

import torch
from torch import nn


class Head(nn.Module):
    """`uses_last_conv`: whether `embed` takes the backbone's full output (True) or its trunk features;
    `distance_score`: whether `score` is minus the Euclidean distance of whole descriptors (else it is a
    network, exported beside the embedder); `score_text`: what the score is, for model cards."""

    uses_last_conv: bool = True
    distance_score: bool = False
    score_text: str
    descriptor_size: int

    @property
    def name(self) -> str:
        return type(self).__name__

    def parts(self, descriptors: torch.Tensor) -> list[tuple[Head, torch.Tensor]]:
        """The heads trained as separate models, each with its columns of (B, descriptor_size) descriptors;
        a plain head: [(self, descriptors)]; a head per tower (`zoo.models.heads.towers`): one per tower."""
        return [(self, descriptors)]

    def embed(self, features: torch.Tensor) -> torch.Tensor:
        """(B, ...) backbone features -> (B, descriptor_size) descriptors."""
        raise NotImplementedError

    def score(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        """(B,) similarity of descriptor pairs (row i of a with row i of b); higher = more likely a match."""
        raise NotImplementedError

    def pairwise(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        """(len(a), len(b)) scores of all pairs, equal to `score` of each pair."""
        raise NotImplementedError

    def pair_scores(self, a: torch.Tensor, b: torch.Tensor, ia: torch.Tensor, ib: torch.Tensor) -> torch.Tensor:
        """(P,) scores of the pairs (a[ia], b[ib]), equal to `score` of each pair."""
        return self.score(a[ia], b[ib])

    def loss(self, a: torch.Tensor, b: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
        """Scalar training loss of descriptor pairs with labels 1 (match) / 0."""
        raise NotImplementedError


def mlp(sizes: list[int]) -> nn.Sequential:
    """Fully connected layers with ReLU after all but the last."""
    layers: list[nn.Module] = []
    for i, (cin, cout) in enumerate(zip(sizes[:-1], sizes[1:])):
        layers.append(nn.Linear(cin, cout))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU(inplace=True))
    return nn.Sequential(*layers)
