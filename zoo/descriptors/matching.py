"""All-pairs matching with a streaming top-k: the N x M score matrix is visited in blocks and never held
whole, so memory is bounded by the block size whatever N and M are.

`pairwise(a_rows, b_rows) -> (n, m)` scores the pairs of two blocks of descriptors (higher = better):
the learned metric head's factorised network, or minus the Euclidean distance.
"""
from __future__ import annotations

from collections.abc import Callable

import torch

Pairwise = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]


def _merge(values: torch.Tensor, index: torch.Tensor, new_values: torch.Tensor, new_index: torch.Tensor, k: int,
           dim: int) -> tuple[torch.Tensor, torch.Tensor]:
    """The k best of two candidate sets along `dim`."""
    values, index = torch.cat([values, new_values], dim), torch.cat([index, new_index], dim)
    values, pick = values.topk(k, dim=dim)
    return values, index.gather(dim, pick)


def top_k_matches(pairwise: Pairwise, a: torch.Tensor, b: torch.Tensor, top_k: int = 1, mutual: bool = True,
                  block: int = 256) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """For each row of `a`, its `top_k` best rows of `b`: index arrays `ia`, `ib` and their scores, best
    first per row. `mutual` keeps a pair only if the row of `a` is also among the `top_k` best of its
    row of `b`."""
    n, m = len(a), len(b)
    k = min(top_k, m)
    if n == 0 or k == 0:
        empty = torch.zeros(0, dtype=torch.long)
        return empty, empty, torch.zeros(0)
    row_val = torch.full((n, k), -torch.inf)
    row_idx = torch.zeros((n, k), dtype=torch.long)
    col_val = torch.full((min(top_k, n), m), -torch.inf)
    col_idx = torch.zeros((min(top_k, n), m), dtype=torch.long)
    kc = col_val.shape[0]
    for i in range(0, n, block):
        rows = slice(i, min(i + block, n))
        for j in range(0, m, block):
            cols = slice(j, min(j + block, m))
            s = pairwise(a[rows], b[cols]).float()
            bk = min(k, s.shape[1])
            v, ix = s.topk(bk, dim=1)
            row_val[rows], row_idx[rows] = _merge(row_val[rows], row_idx[rows], v, ix + j, k, 1)
            bk = min(kc, s.shape[0])
            v, ix = s.topk(bk, dim=0)
            col_val[:, cols], col_idx[:, cols] = _merge(col_val[:, cols], col_idx[:, cols], v, ix + i, kc, 0)
    ia = torch.arange(n).repeat_interleave(k)
    ib, scores = row_idx.flatten(), row_val.flatten()
    if mutual:
        keep = (col_idx[:, ib] == ia).any(dim=0)
        ia, ib, scores = ia[keep], ib[keep], scores[keep]
    return ia, ib, scores


def euclidean(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Minus the Euclidean distance of all pairs (fp32)."""
    return -torch.cdist(a.float(), b.float())
