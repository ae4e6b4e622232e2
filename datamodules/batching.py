"""`PlaceBatches`: training batches of positive pairs drawn around places, so the in-batch negatives include near
misses — other places on the same structure, a metre or a few from each other — and not only random places.

Each batch holds `batch_size / neighbours` anchor pairs drawn at random, each followed by `neighbours - 1`
pairs whose first observation lies within `radius` of the anchor's in the world (same sequence), drawn
among its `datamodules.pairs.NEAR_CANDIDATES` nearest; an anchor with too few neighbours is followed by
random pairs. The model's mining (`zoo.models.mining`, `mining.min_distance`) keeps treating pairs closer
than its distance as the same place, so near misses are the negatives between `mining.min_distance` and
`radius`. An epoch has as many items as random batches would.
"""
from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from torch.utils.data import Sampler

from datamodules.errors import DataError
from datamodules.pairs import near_candidates, pick_valid


class PlaceBatches(Sampler[list[int]]):
    """Batches (lists of item indices) of items with world points `world` (N, 3) in sequences `group` (N,)."""

    def __init__(self, world: np.ndarray, group: np.ndarray, batch_size: int, neighbours: int, radius: float,
                 seed: int = 0):
        if neighbours < 2 or batch_size % neighbours:
            raise DataError(f"data.neighbours={neighbours}: must be >= 2 and divide data.batch_size={batch_size} "
                            "(or 0 for batches of random pairs)")
        if not radius > 0:
            raise DataError(f"data.neighbour_radius={radius}: must be > 0 (m)")
        self.batch_size, self.neighbours = batch_size, neighbours
        index, _ = near_candidates(world, group, radius)
        self.near = np.where(index != np.arange(len(world))[:, None], index, -1)  # not the item itself
        self.rng = np.random.default_rng(seed)
        self.items = len(world)

    def __len__(self) -> int:
        return self.items // self.batch_size

    def __iter__(self) -> Iterator[list[int]]:
        anchors = self.rng.choice(self.items, (len(self), self.batch_size // self.neighbours))
        flat = anchors.ravel()
        has = (self.near[flat] >= 0).any(1)
        chosen = np.repeat(self.rng.integers(0, self.items, len(flat))[:, None], self.neighbours - 1, 1)
        for j in range(self.neighbours - 1):
            chosen[has, j] = pick_valid(self.near, flat[has], self.rng)
        batches = np.concatenate([flat[:, None], chosen], 1).reshape(len(self), self.batch_size)
        yield from batches.tolist()
