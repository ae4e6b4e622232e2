"""`PlaceBatches`: training batches of positive pairs drawn around places, so the in-batch negatives include near
misses — other places on the same structure, a metre or a few from each other — and not only random places.

Each batch holds `batch_size / neighbours` anchor pairs drawn at random, each followed by `neighbours - 1`
distinct pairs of other places near it: another track whose first observation lies `min_distance` to
`radius` from the anchor's in the world (same sequence), drawn among its `NEIGHBOUR_CANDIDATES` nearest.
An anchor with fewer such neighbours is followed by random pairs. Pairs nearer than `min_distance` would be
the same place seen again, which the model's mining (`zoo.models.mining`, `mining.min_distance`) would not
count as negatives anyway. Anchors are drawn with replacement; an epoch has as many batches as random
batches would give. Single-process only (the DataModule refuses it under DDP).
"""
from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from torch.utils.data import Sampler

from datamodules.errors import DataError
from datamodules.pairs import in_band, near_candidates, pick_valid, valid_first

NEIGHBOUR_CANDIDATES = 512  # nearest pairs an anchor's neighbours are drawn among (overlapping windows repeat places)


class PlaceBatches(Sampler[list[int]]):
    """Batches (lists of item indices) of items with world points `world` (N, 3), sequences `group` (N,) and
    tracks `track` (N,)."""

    def __init__(self, world: np.ndarray, group: np.ndarray, track: np.ndarray, batch_size: int, neighbours: int,
                 radius: float, min_distance: float, seed: int = 0) -> None:
        if neighbours < 2 or batch_size % neighbours:
            raise DataError(f"data.neighbours={neighbours}: must be >= 2 and divide data.batch_size={batch_size} "
                            "(or 0 for batches of random pairs)")
        if not radius > min_distance:
            raise DataError(f"data.neighbour_radius={radius}: must exceed data.pairs.negative_min_distance="
                            f"{min_distance} (m)")
        self.batch_size, self.neighbours = batch_size, neighbours
        near = in_band(*near_candidates(world, group, radius, NEIGHBOUR_CANDIDATES), track, min_distance)
        self.compact, self.counts = valid_first(near)
        self.rng = np.random.default_rng(seed)
        self.items = len(world)

    def __len__(self) -> int:
        return self.items // self.batch_size

    def __iter__(self) -> Iterator[list[int]]:
        k = self.neighbours - 1
        anchors = self.rng.choice(self.items, len(self) * (self.batch_size // self.neighbours))
        chosen = self.rng.integers(0, self.items, (len(anchors), k))  # random fill-ins ...
        full = self.counts[anchors] >= k
        chosen[full] = pick_valid(self.compact, self.counts, anchors[full], self.rng, k)  # ... or neighbours
        batches = np.concatenate([anchors[:, None], chosen], 1).reshape(len(self), self.batch_size)
        yield from batches.tolist()
