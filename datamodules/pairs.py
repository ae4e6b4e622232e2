"""Patch pairs: all positives within a track, sampled negatives across tracks, and fixed evaluation sets.

Observations are numbered 0..P-1; `track` gives each its track id (unique within a split), `world` its
world point and `group` its sequence (different sequences share no world frame, so their observations
are always far apart).
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np
import open3d as o3d

from datamodules.errors import DataError

NEAR_CANDIDATES = 256  # nearest observations a near-miss negative is drawn among


@dataclass(frozen=True)
class PairParams:
    """Config key `data.pairs`."""

    neg_per_pos: int = 6
    negative_min_distance: float = 2.0
    negative_max_distance: float | None = None
    test_pairs: int = 100_000
    val_pairs: int = 10_000
    seed: int = 0

    def __post_init__(self) -> None:
        if self.neg_per_pos < 1 or self.test_pairs < 2 or self.val_pairs < 2:
            raise DataError("data.pairs: neg_per_pos must be >= 1, test_pairs and val_pairs >= 2")
        if self.negative_max_distance is not None and not self.negative_max_distance > self.negative_min_distance:
            raise DataError(f"data.pairs.negative_max_distance={self.negative_max_distance}: must exceed "
                            f"negative_min_distance={self.negative_min_distance} (m), or null for random places")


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
                   rng: np.random.Generator, max_distance: float | None = None, max_rounds: int = 100) -> np.ndarray:
    """(count, 2) random pairs of observations of different tracks at least `min_distance` apart; with
    `max_distance`, near misses: of the same sequence and at most `max_distance` apart."""
    if max_distance is not None:
        return near_misses(track, world, group, count, min_distance, max_distance, rng)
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


def near_candidates(world: np.ndarray, group: np.ndarray, radius: float, count: int = NEAR_CANDIDATES
                    ) -> tuple[np.ndarray, np.ndarray]:
    """For each row, its `count` nearest rows of the same group within `radius` in the world (itself
    included; -1 pads) and their distances (N, count)."""
    index = np.full((len(world), count), -1, np.int64)
    dist = np.full((len(world), count), np.inf)
    for g in np.unique(group):
        rows = np.flatnonzero(group == g)
        points = o3d.core.Tensor(np.ascontiguousarray(world[rows], np.float64))
        nns = o3d.core.nns.NearestNeighborSearch(points)
        nns.hybrid_index(radius)
        found, dist2, _ = nns.hybrid_search(points, radius, count)
        found = found.numpy().astype(np.int64)
        index[rows] = np.where(found >= 0, rows[np.maximum(found, 0)], -1)
        dist[rows] = np.where(found >= 0, np.sqrt(np.maximum(dist2.numpy(), 0)), np.inf)
    return index, dist


def in_band(index: np.ndarray, dist: np.ndarray, track: np.ndarray, min_distance: float) -> np.ndarray:
    """`near_candidates`' entries that are other places: another track at least `min_distance` away (else -1)."""
    other = (index >= 0) & (dist >= min_distance) & (track[np.maximum(index, 0)] != track[:, None])
    return np.where(other, index, -1)


def valid_first(candidates: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each row's valid (>= 0) `candidates` entries moved to its front, and how many each row has."""
    valid = candidates >= 0
    order = np.argsort(~valid, axis=1, kind="stable")
    return np.take_along_axis(candidates, order, 1), valid.sum(1)


def pick_valid(compact: np.ndarray, counts: np.ndarray, rows: np.ndarray, rng: np.random.Generator,
               k: int = 1) -> np.ndarray:
    """For each of `rows` (each with at least k valid entries; `valid_first`'s `compact`, `counts`), k of its
    valid entries drawn uniformly without replacement: (len(rows), k)."""
    keys = rng.random((len(rows), compact.shape[1]))
    keys[np.arange(compact.shape[1])[None] >= counts[rows][:, None]] = np.inf  # invalid entries sort last
    return np.take_along_axis(compact[rows], np.argsort(keys, axis=1)[:, :k], 1)


def near_misses(track: np.ndarray, world: np.ndarray, group: np.ndarray, count: int, min_distance: float,
                max_distance: float, rng: np.random.Generator) -> np.ndarray:
    """(count, 2) pairs of observations of different tracks in one sequence, `min_distance` to `max_distance`
    apart in the world: each anchor (drawn uniformly) with one of its partners in that band (uniformly among
    its `NEAR_CANDIDATES` nearest observations); anchors without one are not drawn."""
    compact, counts = valid_first(in_band(*near_candidates(world, group, max_distance), track, min_distance))
    anchors = np.flatnonzero(counts)
    if not len(anchors):
        raise DataError(f"no two observations of a sequence lie data.pairs.negative_min_distance={min_distance} to "
                        f"negative_max_distance={max_distance} m apart: widen the band or use more data")
    anchors = rng.choice(anchors, count)
    return np.stack([anchors, pick_valid(compact, counts, anchors, rng)[:, 0]], 1)


def evaluation_pairs(positives: np.ndarray, track: np.ndarray, world: np.ndarray, group: np.ndarray,
                     count: int, min_distance: float, rng: np.random.Generator,
                     max_distance: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """A fixed set of `count` pairs, half matching (drawn from `positives`), in random order (so any prefix,
    as a shortened validation reads, stays balanced), and their labels."""
    if len(positives) == 0:
        raise DataError("no positive pairs to evaluate on: no keypoint was tracked in these sequences")
    n_pos = count // 2
    pos = positives[rng.choice(len(positives), n_pos, replace=n_pos > len(positives))]
    neg = negative_pairs(track, world, group, count - n_pos, min_distance, rng, max_distance)
    labels = np.r_[np.ones(n_pos, np.int64), np.zeros(count - n_pos, np.int64)]
    order = rng.permutation(count)
    return np.concatenate([pos, neg])[order], labels[order]
