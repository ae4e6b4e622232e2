"""`Ensemble`: several descriptors behind one `Descriptor`, e.g. the same recipe trained at two cube sizes.

Every member describes the same keypoints (sampled as the first member samples them); the descriptor is
the members' descriptors side by side, and a pair's score is the sum of the members' scores. For metric
heads that is the sum of their logit differences (their odds multiplied); members should score on
comparable scales, so mix metric and hinge heads, or learned and handcrafted ones, with care.
Members that see different context err on different pairs, so two cube sizes together beat either alone
(docs/results.md, "Cube sizes").
"""
from __future__ import annotations

import numpy as np
import torch

from datamodules.errors import DataError
from datamodules.patches import PatchExtractor
from zoo.descriptors.base import Descriptor
from zoo.descriptors.matching import Pairwise


class Ensemble(Descriptor, kind="ensemble"):
    """The members' descriptors concatenated; scores summed."""

    def __init__(self, members: list[Descriptor]):
        if len(members) < 2:
            raise DataError(f"an ensemble needs at least two descriptors, got {len(members)}")
        first = members[0]
        self.members = list(members)
        self.name = "Ensemble[" + ", ".join(m.name for m in members) + "]"
        self.identity = "ensemble[" + ", ".join(m.identity for m in members) + "]"
        self.size = sum(m.size for m in members)
        self.keypoint_params, self.sampling_patch, self.patch = first.keypoint_params, first.sampling_patch, first.patch
        self.match_block = min(m.match_block for m in members)
        self.exact_matching = all(m.exact_matching for m in members)
        self.bounds = np.cumsum([0] + [m.size for m in members]).tolist()

    def split(self, x: torch.Tensor) -> list[torch.Tensor]:
        """Each member's columns of (K, size) descriptors."""
        return [x[:, a:b] for a, b in zip(self.bounds[:-1], self.bounds[1:])]

    def _describe(self, extractor: PatchExtractor, keypoints: np.ndarray) -> np.ndarray:
        return np.concatenate([m._describe(extractor, keypoints) for m in self.members], axis=1)

    def _score(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        return sum(m._score(x, y).float() for m, x, y in zip(self.members, self.split(a), self.split(b)))

    def _pair_scores(self, a: torch.Tensor, b: torch.Tensor, ia: torch.Tensor, ib: torch.Tensor) -> torch.Tensor:
        return sum(m._pair_scores(x, y, ia, ib).float() for m, x, y in zip(self.members, self.split(a), self.split(b)))

    @property
    def pairwise(self) -> Pairwise:
        parts = [m.pairwise for m in self.members]

        def scores(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
            return sum(p(x, y).float() for p, x, y in zip(parts, self.split(a), self.split(b)))

        return scores
