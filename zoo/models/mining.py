"""In-batch negatives. Hard ones (config key `mining`): for each patch of a positive pair, the patch of the same
batch that the model scores as most alike among those of other places, trained on as a non-match beside the
batch's own pairs — HardNet's hardest-in-batch mining, for any head through `Head.pairwise`. The candidates
(`mining.candidates`) are the other side's patches (`other_side`: an a among the batch's b, a b among its
a, as HardNet; one score matrix of the a and b patches) or every patch of the batch (`all`: a and b among
both sides, 4x the pairs scored in batches of positive pairs, 2x with a random negative pair per item). Random ones (`shuffled_negatives`): the negative pairs of batches of
positive pairs alone (`data.negatives=in_batch`).

"Other place": another track and either another sequence or a world point at least `min_distance` away (the
rule of the random negatives, `data.pairs.negative_min_distance`, and of `shuffled_negatives`). Without it the
hardest "negative" of a patch is often the same spot seen again (its positive partner, or another track of an
overlapping window): a wrong label. Places are `datamodules.datasets.PatchStore.places` rows: sequence, track,
world point (mm).
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch

from datamodules.errors import DataError
from zoo.models.heads.base import Head

BLOCK_PAIRS = 16384  # pairs scored at once while choosing: bounds memory whatever the batch size
CANDIDATE_RULES = ("other_side", "all")


@dataclass(frozen=True)
class MiningParams:
    """`weight`: of the hard-negative loss beside the pair loss (0 = off); `min_distance` (m) and `candidates`
    (one of `CANDIDATE_RULES`): see above."""

    weight: float = 1.0
    min_distance: float = 2.0
    candidates: str = "other_side"

    def __post_init__(self) -> None:
        if not self.weight >= 0 or not self.min_distance >= 0:
            raise DataError(f"mining: weight={self.weight} and min_distance={self.min_distance} must be >= 0")
        if self.candidates not in CANDIDATE_RULES:
            raise DataError(f"mining.candidates={self.candidates!r}: use one of {', '.join(CANDIDATE_RULES)}")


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


def mined_loss(head: Head, da: torch.Tensor, db: torch.Tensor, places_a: torch.Tensor, places_b: torch.Tensor,
               positive: torch.Tensor, params: MiningParams) -> torch.Tensor:
    """The hard-negative loss of a batch's pairs: descriptors `da`, `db` (P, D) of sides a and b, their
    places (P, 5) and which pairs are positive (P,); the anchors are the positive pairs' patches."""
    if params.candidates == "other_side":
        return other_side_negative_loss(head, da, db, places_a, places_b, positive, params.min_distance)
    places, descriptors = torch.cat([places_a, places_b]), torch.cat([da, db])
    both = torch.cat([positive, positive])
    return hard_negative_loss(head, descriptors[both], descriptors, places[both], places, params.min_distance)


def hard_negative_loss(head: Head, anchors: torch.Tensor, candidates: torch.Tensor, anchor_places: torch.Tensor,
                       candidate_places: torch.Tensor, min_distance: float) -> torch.Tensor:
    """The head's loss on each anchor descriptor paired with its hardest negative among `candidates`, summed
    over the head's separately trained parts (`Head.parts`), each choosing its own negatives."""
    return _over_parts(_hard_negative_loss, head, anchors, candidates, anchor_places, candidate_places, min_distance)


def other_side_negative_loss(head: Head, da: torch.Tensor, db: torch.Tensor, places_a: torch.Tensor,
                             places_b: torch.Tensor, positive: torch.Tensor, min_distance: float) -> torch.Tensor:
    """The head's loss on each positive pair's a with its hardest negative among the b, and its b with its
    hardest among the a (pairs scored a first), summed over the head's parts as `hard_negative_loss`."""
    return _over_parts(_other_side_negative_loss, head, da, db, places_a, places_b, positive, min_distance)


def _over_parts(loss: Callable[..., torch.Tensor], head: Head, x: torch.Tensor, y: torch.Tensor, *args
                ) -> torch.Tensor:
    """`loss(part, x_part, y_part, *args)` of each of the head's parts (`Head.parts`) on its columns, summed."""
    return sum(loss(part, px, py, *args) for (part, px), (_, py) in zip(head.parts(x), head.parts(y)))


def _scores(head: Head, anchors: torch.Tensor, candidates: torch.Tensor) -> torch.Tensor:
    """`head.pairwise` of all pairs, in blocks of anchors, without gradients: (A, N) float scores."""
    block = max(1, BLOCK_PAIRS // max(1, len(candidates)))
    with torch.no_grad():
        return torch.cat([head.pairwise(anchors[start:start + block], candidates).float()
                          for start in range(0, len(anchors), block)])


def _pair_loss(head: Head, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """The head's loss on pairs labelled non-matching; zero (in the graph) for no pairs."""
    if len(a) == 0:
        return a.sum() * 0
    return head.loss(a, b, torch.zeros(len(a), dtype=torch.long, device=a.device))


def _hard_negative_loss(head: Head, anchors: torch.Tensor, candidates: torch.Tensor, anchor_places: torch.Tensor,
                        candidate_places: torch.Tensor, min_distance: float) -> torch.Tensor:
    """One head's hard-negative loss. The choice is made without gradients; the loss of the chosen pairs
    has them. Zero (in the graph) if no anchor has a candidate of another place."""
    if len(anchors) == 0:
        return anchors.sum() * 0
    rows, cols = hardest_negatives(_scores(head, anchors, candidates), anchor_places, candidate_places, min_distance)
    return _pair_loss(head, anchors[rows], candidates[cols])


def _other_side_negative_loss(head: Head, da: torch.Tensor, db: torch.Tensor, places_a: torch.Tensor,
                              places_b: torch.Tensor, positive: torch.Tensor, min_distance: float) -> torch.Tensor:
    """One head's loss of `other_side_negative_loss`, from one (len(da), len(db)) score matrix. Zero (in the
    graph) if no anchor has a candidate of another place."""
    anchors = positive.nonzero().flatten()
    if len(anchors) == 0:
        return da.sum() * 0
    scores = _scores(head, da, db)
    a_anchors, b_negatives = hardest_negatives(scores[anchors], places_a[anchors], places_b, min_distance)
    b_anchors, a_negatives = hardest_negatives(scores.T[anchors], places_b[anchors], places_a, min_distance)
    rows = torch.cat([anchors[a_anchors], a_negatives])  # the pairs' a
    cols = torch.cat([b_negatives, anchors[b_anchors]])  # and b
    return _pair_loss(head, da[rows], db[cols])
