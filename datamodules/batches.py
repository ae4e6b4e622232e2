"""What the datasets give the model: named items, which a DataLoader stacks field by field into batches of
the same type (a leading batch dimension B), so the model reads fields and tells the kinds apart by type.

Pair items hold k pairs each: patches a, b (k, C, R, R), labels (k,) (1: the same place) and, for training,
each patch's place (k, 5) (`PatchStore.places`: sequence, track, world point in mm).
"""
from __future__ import annotations

from typing import NamedTuple

import torch


class Pairs(NamedTuple):
    """Labelled pairs of a fixed evaluation set (`FixedPairs`): one pair an item."""

    a: torch.Tensor
    b: torch.Tensor
    labels: torch.Tensor


class PlacedPairs(NamedTuple):
    """Training pairs with their places (`TrainPairs`, `data.negatives=sampled`): a positive and a random
    negative pair an item; the places let the model mine hard negatives among the batch's other places."""

    a: torch.Tensor
    b: torch.Tensor
    labels: torch.Tensor
    places_a: torch.Tensor
    places_b: torch.Tensor


class PositivePairs(PlacedPairs):
    """Positive training pairs alone with their places (`data.negatives=in_batch`): one pair an item, labels
    all 1; the model pairs patches of other items (of other places) as the negatives."""

    __slots__ = ()


class IndexedPatch(NamedTuple):
    """One patch of the test pairs (`PairPatches`) and its item index, which the pairs refer to."""

    patch: torch.Tensor
    index: int
