"""Torch datasets over the cache: a patch store and the two kinds of pair items."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from datamodules.augment import AugmentParams, augment
from datamodules.patches import decode
from datamodules.storage import PartPatches


class PatchStore:
    """The patches of one split, spread over per-sequence memory-mapped parts (dense or sparse, see
    `datamodules.storage`), by global index.

    Parts are opened lazily in each process, so DataLoader workers map them instead of copying them.
    """

    def __init__(self, parts: list[Path], sizes: list[int], channels: tuple[str, ...], resolution: int):
        self.parts, self.channels, self.resolution = parts, channels, resolution
        self.offsets = np.r_[0, np.cumsum(sizes)].astype(np.int64)
        self._maps: list[PartPatches] | None = None
        self._pid: int | None = None

    def __len__(self) -> int:
        return int(self.offsets[-1])

    def codes(self, index: np.ndarray) -> np.ndarray:
        """uint8 patches (len(index), 2, R, R) of the given global indices."""
        if self._pid != os.getpid():
            self._maps = [PartPatches(d, self.resolution) for d in self.parts]
            self._pid = os.getpid()
        index = np.asarray(index, np.int64)
        part = np.searchsorted(self.offsets, index, side="right") - 1
        r = self.resolution
        out = np.empty((len(index), 2, r, r), np.uint8)
        for p in np.unique(part):
            sel = part == p
            out[sel] = self._maps[p].rows(index[sel] - self.offsets[p])
        return out

    def __getitem__(self, index: np.ndarray) -> torch.Tensor:
        """Decoded float32 patches (len(index), C, R, R) with the selected channels."""
        return torch.from_numpy(decode(self.codes(index), self.channels))

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_maps": None, "_pid": None}


class TrainPairs(Dataset):
    """Item n: negative pair n and positive pair n // neg_per_pos — every batch is balanced, and an
    epoch is one pass over the negatives. Returns (a, b, label, place_a, place_b) with a, b (2, C, R, R),
    label [1, 0] and each patch's place (2, 4): sequence index and world point, from `places` (P, 4), for
    in-batch mining (`zoo.mining`); each patch augmented on its own where `augment` is active
    (`datamodules.augment`)."""

    def __init__(self, store: PatchStore, positives: np.ndarray, negatives: np.ndarray, places: np.ndarray,
                 augment: AugmentParams | None = None, cube_size: float = 1.6):
        self.store, self.positives, self.negatives = store, positives, negatives
        self.places = torch.as_tensor(np.asarray(places, np.float32))
        self.ratio = max(1, len(negatives) // max(1, len(positives)))
        self.augment, self.cube_size = augment, cube_size  # None: no augmentation

    def __len__(self) -> int:
        return len(self.negatives)

    def __getitem__(self, n: int):
        return self.__getitems__([n])[0]

    def __getitems__(self, items: list[int]) -> list[tuple[torch.Tensor, torch.Tensor, torch.Tensor]]:
        """A DataLoader batch at once: one store read and one augmentation for all its patches."""
        n = np.asarray(items, np.int64)
        pos = self.positives[np.minimum(n // self.ratio, len(self.positives) - 1)]
        neg = self.negatives[n]
        patches = self.store[np.stack([pos[:, 0], neg[:, 0], pos[:, 1], neg[:, 1]], 1).ravel()]
        if self.augment is not None and self.augment.active:
            patches = augment(patches, self.store.channels, self.augment, self.cube_size)
        patches = patches.view(len(n), 4, *patches.shape[1:])
        places = self.places[np.stack([pos[:, 0], neg[:, 0], pos[:, 1], neg[:, 1]], 1)]
        label = torch.tensor([1, 0])
        return [(p[:2], p[2:], label, w[:2], w[2:]) for p, w in zip(patches, places)]


class FixedPairs(Dataset):
    """A fixed evaluation set: item n is pair n, (a, b, label) with a, b (1, C, R, R), label (1,)."""

    def __init__(self, store: PatchStore, pairs: np.ndarray, labels: np.ndarray):
        self.store, self.pairs, self.labels = store, pairs, labels

    def __len__(self) -> int:
        return len(self.pairs)

    def __getitem__(self, n: int):
        patches = self.store[self.pairs[n]]
        return patches[:1], patches[1:], torch.tensor([int(self.labels[n])])
