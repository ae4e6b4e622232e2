"""One head per tower (`backbone=towers`), each trained with a loss of its own; a pair's score is the sum
of the towers' scores: an ensemble of one model per cube edge, trained in one run.

With one head over all towers (`head=metric`), the head learns one metric of both cubes jointly and may
lean on whichever cube is easier; here each tower and its head learn as a single-scale model would, on
the same batches (the loss is the sum of the towers' losses, so no gradient crosses towers; mined
negatives are chosen per tower, `zoo.models.mining`), as the separately trained models of an `zoo.descriptors.ensemble`.
The logged losses are these sums, so they read about `towers` times a single model's.
"""
from __future__ import annotations

import torch
from torch import nn

from datamodules.errors import DataError
from zoo.models.groups import per_group
from zoo.models.heads.base import Head
from zoo.registry import HEADS


@HEADS.register("towers", receives=("towers",))
class TowersHead(Head):
    """`towers` copies of the `head` config (a head's config, as in `conf/head/`), tower i's on the i-th
    equal share of the features and of the descriptor (tower-major, as `zoo.models.backbones.towers` lays them)."""

    def __init__(self, descriptor_size: int, trunk_size: int, towers: int = 1, head: dict | None = None):
        super().__init__()
        if towers < 2:
            raise DataError("head=towers: one head per tower of backbone=towers, but the backbone has no towers; "
                            "use backbone=towers 'data.patch.scales=[1,1.5]' or a single head (head=metric)")
        self.heads = nn.ModuleList(HEADS.build_copies(head, "head.head", towers, "towers", "metric",
                                                      descriptor_size=descriptor_size // towers,
                                                      trunk_size=trunk_size // towers))
        self.uses_last_conv = self.heads[0].uses_last_conv
        self.descriptor_size = sum(h.descriptor_size for h in self.heads)
        self.score_text = (f"sum over {towers} towers of the {self.heads[0].score_text}, tower i's on the i-th "
                           f"{self.heads[0].descriptor_size} descriptor columns")

    @property
    def name(self) -> str:
        return f"TowersHead[{self.heads[0].name}]"

    def parts(self, descriptors: torch.Tensor) -> list[tuple[Head, torch.Tensor]]:
        columns = descriptors.chunk(len(self.heads), dim=1)
        return [(h, columns[i]) for i, h in enumerate(self.heads)]

    def embed(self, features: torch.Tensor) -> torch.Tensor:
        return per_group([h.embed for h in self.heads], features)

    def _summed(self, method: str, a: torch.Tensor, b: torch.Tensor, *args) -> torch.Tensor:
        """Each tower's head's `method` on its columns of a and b, summed over the towers."""
        return sum(getattr(h, method)(x, y, *args) for (h, x), (_, y) in zip(self.parts(a), self.parts(b)))

    def score(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        return self._summed("score", a, b)

    def pairwise(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        return self._summed("pairwise", a, b)

    def pair_scores(self, a: torch.Tensor, b: torch.Tensor, ia: torch.Tensor, ib: torch.Tensor) -> torch.Tensor:
        return self._summed("pair_scores", a, b, ia, ib)

    def loss(self, a: torch.Tensor, b: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
        return self._summed("loss", a, b, labels)
