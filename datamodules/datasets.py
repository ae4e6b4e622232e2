"""Torch datasets over the cache: a patch store and the two kinds of pair items."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from datamodules.augment import AugmentParams, augment
from datamodules.batches import IndexedPatch, Pairs, PlacedPairs, PositivePairs
from datamodules.patches import PatchParams, decode
from datamodules.storage import PartPatches


class PatchStore:
    """The patches of one split, spread over per-sequence memory-mapped parts (dense or sparse, see
    `datamodules.storage`), by global index, and the places they were cut at.

    Parts are opened lazily in each process, so DataLoader workers map them instead of copying them.
    `place_base` (sequence, track) shifts the place ids, so stores of several data parts stay apart.
    """

    def __init__(self, parts: list[Path], sizes: list[int], channels: tuple[str, ...], patch: PatchParams):
        self.parts, self.channels, self.patch = parts, channels, patch
        self.offsets = np.r_[0, np.cumsum(sizes)].astype(np.int64)
        self.place_base = (0, 0)
        self._maps: list[tuple[PartPatches, np.ndarray, np.ndarray]] | None = None
        self._track_counts: np.ndarray | None = None
        self._pid: int | None = None

    def __len__(self) -> int:
        return int(self.offsets[-1])

    def _open(self) -> list[tuple[PartPatches, np.ndarray, np.ndarray]]:
        """Per part: its patches, world points and track ids, mapped once per process."""
        if self._pid != os.getpid():
            self._maps = [(PartPatches(d, self.patch.resolution), *(np.load(d / f"{name}.npy", mmap_mode="r")
                                                               for name in ("world", "track")))
                          for d in self.parts]
            self._track_counts = np.array([int(track.max()) + 1 if len(track) else 0 for *_, track in self._maps],
                                          np.int64)
            self._pid = os.getpid()
        return self._maps

    def _gather(self, index: np.ndarray, read, shape: tuple[int, ...], dtype) -> np.ndarray:
        """`read(part, rows)` of each part that the global indices fall in, in the order of `index`."""
        index = np.asarray(index, np.int64)
        part = np.searchsorted(self.offsets, index, side="right") - 1
        out = np.empty((len(index), *shape), dtype)
        for p in np.unique(part):
            sel = part == p
            out[sel] = read(p, index[sel] - self.offsets[p])
        return out

    def codes(self, index: np.ndarray) -> np.ndarray:
        """uint8 patches (len(index), 2 x scales, R, R) of the given global indices."""
        shape = (self.patch.code_channels, self.patch.resolution, self.patch.resolution)
        return self._gather(index, lambda p, rows: self._open()[p][0].rows(rows), shape, np.uint8)

    @property
    def track_count(self) -> int:
        """Track ids used by the store's places (without `place_base`)."""
        self._open()
        return int(self._track_counts.sum())

    def places(self, index: np.ndarray) -> np.ndarray:
        """int64 places (len(index), 5) of the given global indices: sequence (part) number and track id, both
        unique within the store (plus `place_base`), and the world point in mm. Integers: a batch cast to
        half precision keeps them."""
        self._open()
        track_start = self.place_base[1] + np.r_[0, np.cumsum(self._track_counts)]

        def read(p: int, rows: np.ndarray) -> np.ndarray:
            _, world, track = self._open()[p]
            return np.c_[np.full(len(rows), self.place_base[0] + p), track[rows] + track_start[p],
                         np.round(world[rows] * 1000.0)]

        return self._gather(index, read, (5,), np.int64)

    def __getitem__(self, index: np.ndarray) -> torch.Tensor:
        """Decoded float32 patches (len(index), C, R, R) with the selected channels."""
        return torch.from_numpy(decode(self.codes(index), self.channels))

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_maps": None, "_pid": None}


NEGATIVES = ("in_batch", "sampled")  # config key data.negatives: where a training batch's negative pairs come from


class TrainPairs(Dataset):
    """Training items with each patch's place (for the model's in-batch negatives: `zoo.models.mining`),
    each patch augmented on its own where `augment` is active (`datamodules.augment`). With `negatives`:

    - `sampled`: item n (`PlacedPairs`) is positive pair n // neg_per_pos and negative pair n, a, b
      (2, C, R, R) and labels [1, 0]: every batch is balanced, and an epoch is one pass over the negatives;
    - `in_batch`: item n (`PositivePairs`) is positive pair n, a, b (1, C, R, R) and labels [1]: an epoch is
      one pass over the positives, and the model pairs patches of other items as negatives
      (`zoo.models.mining.shuffled_negatives`), so every patch it describes belongs to a positive pair.
    """

    def __init__(self, store: PatchStore, positives: np.ndarray, negatives: np.ndarray,
                 augment: AugmentParams | None = None, negative_source: str = "in_batch"):
        self.store, self.positives, self.negatives = store, positives, negatives
        self.ratio = max(1, len(negatives) // max(1, len(positives)))
        self.augment = augment  # None: no augmentation
        self.in_batch = negative_source == "in_batch"

    def __len__(self) -> int:
        return len(self.positives) if self.in_batch else len(self.negatives)

    def __getitem__(self, n: int):
        return self.__getitems__([n])[0]

    def __getitems__(self, items: list[int]) -> list[PlacedPairs]:
        """A DataLoader batch at once: one store read and one augmentation for all its patches."""
        n = np.asarray(items, np.int64)
        if self.in_batch:
            index = self.positives[n].ravel()  # a0, b0, a1, b1, ...
        else:
            pos = self.positives[np.minimum(n // self.ratio, len(self.positives) - 1)]
            neg = self.negatives[n]
            index = np.stack([pos[:, 0], neg[:, 0], pos[:, 1], neg[:, 1]], 1).ravel()
        patches = self.store[index]
        if self.augment is not None and self.augment.active:
            patches = augment(patches, self.store.channels, self.augment, self.store.patch.cubes)
        k = 1 if self.in_batch else 2  # pairs per item
        patches = patches.view(len(n), 2 * k, *patches.shape[1:])
        places = torch.from_numpy(self.store.places(index)).view(len(n), 2 * k, 5)
        label = torch.tensor([1] if self.in_batch else [1, 0])
        item = PositivePairs if self.in_batch else PlacedPairs
        return [item(p[:k], p[k:], label, w[:k], w[k:]) for p, w in zip(patches, places)]


class FixedPairs(Dataset):
    """A fixed evaluation set: item n is pair n (`Pairs`), a, b (1, C, R, R) and labels (1,)."""

    def __init__(self, store: PatchStore, pairs: np.ndarray, labels: np.ndarray):
        self.store, self.pairs, self.labels = store, pairs, labels

    def __len__(self) -> int:
        return len(self.pairs)

    def __getitem__(self, n: int) -> Pairs:
        patches = self.store[self.pairs[n]]
        return Pairs(patches[:1], patches[1:], torch.tensor([int(self.labels[n])]))


class PairPatches(Dataset):
    """The patches of fixed pair sets, each once: item n is patch n (C, R, R) and n; `pairs` (P, 2) index the
    items and `labels` (P,) are the sets' pairs one after another (`IndexedPatch`). A test describes each patch once and
    scores the pairs from the descriptors: the simulated test's 100,000 pairs hold ~10,000 patches. Items
    come in the order the pairs first name them, so the first batches complete the first (shuffled,
    balanced) pairs, as `limit_test_batches` or `fast_dev_run` need."""

    def __init__(self, sets: list[FixedPairs]):
        self.stores = [s.store for s in sets]
        self.rows, pairs, start = [], [], 0
        for s in sets:
            rows, first, inverse = np.unique(s.pairs, return_index=True, return_inverse=True)
            order = np.argsort(first)
            rank = np.empty_like(order)
            rank[order] = np.arange(len(order))
            self.rows.append(rows[order])
            pairs.append(rank[inverse].reshape(s.pairs.shape) + start)
            start += len(rows)
        self.ends = np.cumsum([len(r) for r in self.rows])
        self.pairs = np.concatenate(pairs).astype(np.int64)
        self.labels = np.concatenate([s.labels for s in sets])

    def __len__(self) -> int:
        return int(self.ends[-1])

    def __getitem__(self, n: int):
        return self.__getitems__([n])[0]

    def __getitems__(self, items: list[int]) -> list[IndexedPatch]:
        """A DataLoader batch at once: one store read per set."""
        n = np.asarray(items, np.int64)
        part = np.searchsorted(self.ends, n, side="right")
        out: list = [None] * len(n)
        for p in np.unique(part):
            where = np.flatnonzero(part == p)
            local = n[where] - (self.ends[p - 1] if p else 0)
            for k, patch in zip(where, self.stores[p][self.rows[p][local]]):
                out[k] = IndexedPatch(patch, int(n[k]))
        return out
