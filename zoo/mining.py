"""In-batch negatives. Hard ones (config key `mining`): for each patch of a positive pair, the patch of the same
batch that the model scores as most alike among those of other places, trained on as a non-match beside the
batch's own pairs — HardNet's hardest-in-batch mining, for any head through `Head.pairwise`. Random ones
(`shuffled_negatives`): the negative pairs of batches of positive pairs alone (`data.negatives=in_batch`).

"Other place": another track and either another sequence or a world point at least `min_distance` away (the
rule of the random negatives, `data.pairs.negative_min_distance`, and of `shuffled_negatives`). Without it the
hardest "negative" of a patch is often the same spot seen again (its positive partner, or another track of an
overlapping window): a wrong label. Places are `datamodules.datasets.PatchStore.places` rows: sequence, track,
world point (mm).
"""
from __future__ import annotations

from dataclasses import dataclass

import torch

from datamodules.errors import DataError
from zoo.heads.base import Head

BLOCK_PAIRS = 16384  # pairs scored at once while choosing: bounds memory whatever the batch size


@dataclass(frozen=True)
class MiningParams:
    """`weight`: of the hard-negative loss beside the pair loss (0 = off); `min_distance` (m): see above."""

    weight: float = 1.0
    min_distance: float = 2.0

    def __post_init__(self) -> None:
        if not self.weight >= 0 or not self.min_distance >= 0:
            raise DataError(f"mining: weight={self.weight} and min_distance={self.min_distance} must be >= 0")


def other_places(a: torch.Tensor, b: torch.Tensor, min_distance: float) -> torch.Tensor:
    """Whether places `a` (..., 5) and `b` (..., 5), broadcast against each other, are other places."""
    same_track = a[..., 1] == b[..., 1]
    same_sequence = a[..., 0] == b[..., 0]
    near = (a[..., 2:].double() - b[..., 2:].double()).norm(dim=-1) < 1000.0 * min_distance
    return ~(same_track | (same_sequence & near))


def hardest_negatives(scores: torch.Tensor, anchors: torch.Tensor, candidates: torch.Tensor, min_distance: float
                      ) -> tuple[torch.Tensor, torch.Tensor]:
    """Rows of `scores` (A, N) and their best-scoring column among the candidates of other places, for the
    places `anchors` (A, 5) and `candidates` (N, 5). Anchors with no candidate of another place are left out."""
    allowed = other_places(anchors[:, None], candidates[None], min_distance)
    rows = allowed.any(1).nonzero().flatten()
    return rows, scores.masked_fill(~allowed, float("-inf"))[rows].argmax(1)


def shuffled_negatives(places_a: torch.Tensor, places_b: torch.Tensor, min_distance: float
                       ) -> tuple[torch.Tensor, torch.Tensor]:
    """Random negative pairs within a batch of positive pairs (`data.negatives=in_batch`): item i's a with
    the b of item i + s (wrapping; one random shift s in [1, B) per batch), where that is another place.
    Returns the (a, b) item indices of the pairs kept, for the places `places_a`, `places_b` (B, 5)."""
    items = len(places_a)
    if items < 2:
        return (torch.zeros(0, dtype=torch.long, device=places_a.device),) * 2
    shift = int(torch.randint(1, items, ()))
    rows = torch.arange(items, device=places_a.device)
    cols = (rows + shift) % items
    keep = other_places(places_a, places_b[cols], min_distance)
    return rows[keep], cols[keep]


def hard_negative_loss(head: Head, anchors: torch.Tensor, candidates: torch.Tensor, anchor_places: torch.Tensor,
                       candidate_places: torch.Tensor, min_distance: float) -> torch.Tensor:
    """The head's loss on each anchor descriptor paired with its hardest negative among `candidates`, summed
    over the head's separately trained parts (`Head.parts`), each choosing its own negatives."""
    return sum(_hard_negative_loss(part, x, y, anchor_places, candidate_places, min_distance)
               for (part, x), (_, y) in zip(head.parts(anchors), head.parts(candidates)))


def _hard_negative_loss(head: Head, anchors: torch.Tensor, candidates: torch.Tensor, anchor_places: torch.Tensor,
                        candidate_places: torch.Tensor, min_distance: float) -> torch.Tensor:
    """One head's hard-negative loss. The choice is made without gradients, in blocks of anchors; the loss
    of the chosen pairs has them. Zero (in the graph) if no anchor has a candidate of another place."""
    if len(anchors) == 0:
        return anchors.sum() * 0
    block = max(1, BLOCK_PAIRS // max(1, len(candidates)))
    rows, cols = [], []
    with torch.no_grad():
        for start in range(0, len(anchors), block):
            scores = head.pairwise(anchors[start:start + block], candidates).float()
            r, c = hardest_negatives(scores, anchor_places[start:start + block], candidate_places, min_distance)
            rows.append(r + start)
            cols.append(c)
    rows, cols = torch.cat(rows), torch.cat(cols)
    if len(rows) == 0:
        return anchors.sum() * 0
    return head.loss(anchors[rows], candidates[cols], torch.zeros(len(rows), dtype=torch.long, device=anchors.device))
