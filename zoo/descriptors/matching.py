"""Matching two sets of descriptors, exactly or through candidates.

Exact (`top_k_matches`): all pairs with a streaming top-k — the N x M score matrix is visited in blocks and
never held whole, so memory is bounded by the block size whatever N and M are. `pairwise(a_rows, b_rows) ->
(n, m)` scores the pairs of two blocks of descriptors (higher = better): the learned metric head's
factorised network, or minus the Euclidean distance.

Through candidates (`candidate_matches`): a learned metric costs ~1 M multiply-adds a pair, so all pairs of
two whole scans (10,000 x 10,000) take minutes on a CPU. Instead each descriptor's `candidates` nearest
descriptors of the other side (Euclidean, on their `CANDIDATE_DIMS` principal components: a few GFLOP for
10,000 x 10,000) are scored by the metric, and each keypoint keeps its best-scoring candidates: the
metric decides, over a short list. It finds a pair of the exact matcher whenever each side's best is among
the other's candidates, which `zoo.bench 'suites=[matching]'` measures.
"""
from __future__ import annotations

from collections.abc import Callable

import torch

Pairwise = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]
PairScores = Callable[[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]
CANDIDATE_DIMS = 64  # principal components the candidate search compares
CANDIDATES = 8  # each descriptor's candidates: its nearest of the other side


def _merge(values: torch.Tensor, index: torch.Tensor, new_values: torch.Tensor, new_index: torch.Tensor, k: int,
           dim: int) -> tuple[torch.Tensor, torch.Tensor]:
    """The k best of two candidate sets along `dim`."""
    values, index = torch.cat([values, new_values], dim), torch.cat([index, new_index], dim)
    values, pick = values.topk(k, dim=dim)
    return values, index.gather(dim, pick)


def _best_both_ways(pairwise: Pairwise, a: torch.Tensor, b: torch.Tensor, k: int, block: int
                    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Each row of `a`'s k best rows of `b` (scores and indices, (n, k)) and each row of `b`'s k best
    rows of `a` (indices, (k', m)), in one pass over the score matrix."""
    n, m = len(a), len(b)
    k, kc = min(k, m), min(k, n)
    row_val, row_idx = torch.full((n, k), -torch.inf), torch.zeros((n, k), dtype=torch.long)
    col_val, col_idx = torch.full((kc, m), -torch.inf), torch.zeros((kc, m), dtype=torch.long)
    for i in range(0, n, block):
        rows = slice(i, min(i + block, n))
        for j in range(0, m, block):
            cols = slice(j, min(j + block, m))
            s = pairwise(a[rows], b[cols]).float()
            v, ix = s.topk(min(k, s.shape[1]), dim=1)
            row_val[rows], row_idx[rows] = _merge(row_val[rows], row_idx[rows], v, ix + j, k, 1)
            v, ix = s.topk(min(kc, s.shape[0]), dim=0)
            col_val[:, cols], col_idx[:, cols] = _merge(col_val[:, cols], col_idx[:, cols], v, ix + i, kc, 0)
    return row_val, row_idx, col_idx


def _empty() -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    empty = torch.zeros(0, dtype=torch.long)
    return empty, empty, torch.zeros(0)


def top_k_matches(pairwise: Pairwise, a: torch.Tensor, b: torch.Tensor, top_k: int = 1, mutual: bool = True,
                  block: int = 256) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """For each row of `a`, its `top_k` best rows of `b`: index arrays `ia`, `ib` and their scores, best
    first per row. `mutual` keeps a pair only if the row of `a` is also among the `top_k` best of its
    row of `b`."""
    if len(a) == 0 or len(b) == 0 or top_k < 1:
        return _empty()
    row_val, row_idx, col_idx = _best_both_ways(pairwise, a, b, top_k, block)
    ia = torch.arange(len(a)).repeat_interleave(row_idx.shape[1])
    ib, scores = row_idx.flatten(), row_val.flatten()
    if mutual:
        keep = (col_idx[:, ib] == ia).any(dim=0)
        ia, ib, scores = ia[keep], ib[keep], scores[keep]
    return ia, ib, scores


def euclidean(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Minus the Euclidean distance of all pairs (fp32)."""
    return -torch.cdist(a.float(), b.float())


def principal_components(a: torch.Tensor, b: torch.Tensor, dims: int = CANDIDATE_DIMS
                         ) -> tuple[torch.Tensor, torch.Tensor]:
    """Both sets projected on the `dims` principal axes of their union (centred): Euclidean distances of
    the projections approximate those of the descriptors at a fraction of the cost."""
    centred = torch.cat([a, b]).double()
    centred -= centred.mean(0)
    if centred.shape[1] > dims:
        _, vectors = torch.linalg.eigh(centred.T @ centred)  # ascending eigenvalues: deterministic, exact
        centred = centred @ vectors[:, -dims:]
    return centred[: len(a)].float(), centred[len(a):].float()


def _by_group(group: torch.Tensor, scores: torch.Tensor) -> torch.Tensor:
    """The order that sorts entries by group, best score first within each."""
    order = torch.sort(scores, descending=True, stable=True).indices
    return order[torch.sort(group[order], stable=True).indices]


def _rank_within(group: torch.Tensor, scores: torch.Tensor) -> torch.Tensor:
    """Each entry's rank (0 = best score) among the entries of its group."""
    order = _by_group(group, scores)
    ranked = group[order]
    start = torch.searchsorted(ranked, ranked)
    rank = torch.empty_like(order)
    rank[order] = torch.arange(len(order)) - start
    return rank


def candidate_matches(score_pairs: PairScores, a: torch.Tensor, b: torch.Tensor, candidates: int, top_k: int = 1,
                      mutual: bool = True, block: int = 1024) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """`top_k_matches` over candidate pairs only: each row's `candidates` nearest rows of the other side
    (Euclidean on `principal_components`), scored by `score_pairs(a, b, ia, ib)`; for each row of `a`
    its `top_k` best-scoring candidates, `mutual`: a pair is kept only if its row of `a` is also among
    the `top_k` best candidates of its row of `b`. Pairs best first per row of `a`."""
    n, m = len(a), len(b)
    if n == 0 or m == 0 or top_k < 1:
        return _empty()
    pa, pb = principal_components(a, b)
    _, row_idx, col_idx = _best_both_ways(euclidean, pa, pb, candidates, block)
    ia = torch.cat([torch.arange(n).repeat_interleave(row_idx.shape[1]), col_idx.flatten()])
    ib = torch.cat([row_idx.flatten(), torch.arange(m).repeat(col_idx.shape[0])])
    key = torch.unique(ia * m + ib)
    ia, ib = key // m, key % m
    scores = score_pairs(a, b, ia, ib).float()
    keep = _rank_within(ia, scores) < top_k
    if mutual:
        keep &= _rank_within(ib, scores) < top_k
    ia, ib, scores = ia[keep], ib[keep], scores[keep]
    order = _by_group(ia, scores)
    return ia[order], ib[order], scores[order]
