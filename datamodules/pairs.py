"""Patch pairs: all positives within a track, sampled negatives across tracks, and fixed evaluation sets.

Observations are numbered 0..P-1; `track` gives each its track id (unique within a split), `world` its
world point and `group` its sequence (different sequences share no world frame, so their observations
are always far apart).
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np

from datamodules.errors import DataError


@dataclass(frozen=True)
class PairParams:
    """Config key `data.pairs`."""

    neg_per_pos: int = 6
    negative_min_distance: float = 2.0
    test_pairs: int = 100_000
    val_pairs: int = 10_000
    seed: int = 0

    def __post_init__(self) -> None:
        if self.neg_per_pos < 1 or self.test_pairs < 2 or self.val_pairs < 2:
            raise DataError("data.pairs: neg_per_pos must be >= 1, test_pairs and val_pairs >= 2")


def positive_pairs(track: np.ndarray) -> np.ndarray:
    """(M, 2) every pair of observations that share a track (observations of a track are contiguous)."""
    starts = np.flatnonzero(np.r_[True, track[1:] != track[:-1]])
    lengths = np.diff(np.r_[starts, len(track)])
    pairs = []
    for length in np.unique(lengths):
        base = starts[lengths == length]
        combo = np.array(list(combinations(range(length), 2)), np.int64).reshape(-1, 2)
        pairs.append((base[:, None, None] + combo[None]).reshape(-1, 2))
    return np.concatenate(pairs) if pairs else np.zeros((0, 2), np.int64)


def negative_pairs(track: np.ndarray, world: np.ndarray, group: np.ndarray, count: int, min_distance: float,
                   rng: np.random.Generator, max_rounds: int = 100) -> np.ndarray:
    """(count, 2) random pairs of observations of different tracks at least `min_distance` apart."""
    out = rng.integers(0, len(track), (count, 2))
    bad = np.ones(count, bool)
    for _ in range(max_rounds):
        a, b = out[bad, 0], out[bad, 1]
        far = (group[a] != group[b]) | (np.linalg.norm(world[a] - world[b], axis=1) >= min_distance)
        still = (track[a] == track[b]) | ~far
        idx = np.flatnonzero(bad)
        bad[idx[~still]] = False
        if not bad.any():
            return out
        out[bad] = rng.integers(0, len(track), (bad.sum(), 2))
    raise DataError(f"could not draw {count} negatives at least data.pairs.negative_min_distance="
                    f"{min_distance} m apart; lower it or use more data")


def evaluation_pairs(positives: np.ndarray, track: np.ndarray, world: np.ndarray, group: np.ndarray,
                     count: int, min_distance: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A fixed set of `count` pairs, half matching (drawn from `positives`), in random order (so any prefix,
    as a shortened validation reads, stays balanced), and their labels."""
    if len(positives) == 0:
        raise DataError("no positive pairs to evaluate on: no keypoint was tracked in these sequences")
    n_pos = count // 2
    pos = positives[rng.choice(len(positives), n_pos, replace=n_pos > len(positives))]
    neg = negative_pairs(track, world, group, count - n_pos, min_distance, rng)
    labels = np.r_[np.ones(n_pos, np.int64), np.zeros(count - n_pos, np.int64)]
    order = rng.permutation(count)
    return np.concatenate([pos, neg])[order], labels[order]
