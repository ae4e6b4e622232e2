"""In-batch hard negatives (config key `mining`): for each patch of a positive pair, the patch of the same
batch that the model scores as most alike among those of other places, trained on as a non-match beside
the batch's own pairs — HardNet's hardest-in-batch mining, for any head through `Head.pairwise`.

"Other place": another sequence, or a world point at least `min_distance` away (the rule of the random
negatives, `data.pairs.negative_min_distance`). Without that rule the hardest "negative" of a patch is often
the same spot seen again (another track of an overlapping window, or the positive partner), a wrong label.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch

from datamodules.errors import DataError
from zoo.heads.base import Head


@dataclass(frozen=True)
class MiningParams:
    """`weight`: of the hard-negative loss beside the pair loss (0 = off); `min_distance` (m): see above."""

    weight: float = 1.0
    min_distance: float = 2.0

    def __post_init__(self) -> None:
        if not self.weight >= 0 or not self.min_distance >= 0:
            raise DataError(f"mining: weight={self.weight} and min_distance={self.min_distance} must be >= 0")


def hardest_negatives(scores: torch.Tensor, anchors: torch.Tensor, candidates: torch.Tensor, min_distance: float
                      ) -> tuple[torch.Tensor, torch.Tensor]:
    """Rows of `scores` (A, N) and their best-scoring column among the candidates of other places.

    `anchors` (A, 4) and `candidates` (N, 4) are places: sequence index, then the world point. Anchors with
    no candidate of another place are left out.
    """
    same_sequence = anchors[:, None, 0] == candidates[None, :, 0]
    near = torch.cdist(anchors[:, 1:].double(), candidates[:, 1:].double()) < min_distance
    allowed = ~(same_sequence & near)
    masked = scores.masked_fill(~allowed, float("-inf"))
    rows = allowed.any(1).nonzero().flatten()
    return rows, masked[rows].argmax(1)


def hard_negative_loss(head: Head, anchors: torch.Tensor, candidates: torch.Tensor, anchor_places: torch.Tensor,
                       candidate_places: torch.Tensor, min_distance: float) -> torch.Tensor:
    """The head's loss on each anchor descriptor paired with its hardest negative among `candidates`; the
    choice is made without gradients, the loss of the chosen pairs has them. Zero if no anchor has one."""
    with torch.no_grad():
        scores = head.pairwise(anchors.detach(), candidates.detach()).float()
    rows, cols = hardest_negatives(scores, anchor_places, candidate_places, min_distance)
    if len(rows) == 0:
        return anchors.sum() * 0
    return head.loss(anchors[rows], candidates[cols], torch.zeros(len(rows), dtype=torch.long,
                                                                  device=anchors.device))
