"""Matching metrics: FPR95 as a torchmetrics `Metric`, and its functional form.

FPR95 is the false-positive rate FP / (FP + TN) at the first threshold (scores descending) where the
true-positive rate reaches 0.95, as in HardNet's evaluation code. Scores are "higher = more alike":
the logit difference for the metric head (ranks as P(match)), minus the Euclidean distance for embeddings and handcrafted descriptors.
"""
from __future__ import annotations

import math

import torch
from torchmetrics import Metric
from torchmetrics.utilities import dim_zero_cat


def fpr_at_tpr(scores: torch.Tensor, labels: torch.Tensor, tpr_level: float = 0.95,
               within: torch.Tensor | None = None) -> float:
    """False-positive rate at the first threshold (scores descending) whose true-positive rate reaches
    `tpr_level`: the k-th best positive's score, k = ceil(tpr_level x positives). `within` (a bool per pair):
    the rate among the negatives it selects, at that same threshold of all pairs; which negatives a
    descriptor confuses at FPR95's operating point. NaN without positives or selected negatives.
    The threshold is a score, not a probability: torchmetrics' ROC maps scores outside [0, 1] through a
    sigmoid, which ties every score above ~37 in float64."""
    scores, labels = torch.as_tensor(scores).flatten().double(), torch.as_tensor(labels).flatten().long()
    positives = scores[labels == 1].sort(descending=True).values
    negative = labels == 0
    if within is not None:
        negative &= torch.as_tensor(within).flatten().bool()
    if not len(positives) or not negative.any():
        return float("nan")
    threshold = positives[math.ceil(tpr_level * len(positives) - 1e-9) - 1]
    return float((scores[negative] >= threshold).double().mean())


class FPR95(Metric):
    """Accumulates (score, label) pairs over batches; `compute()` gives FPR at 95% TPR."""

    is_differentiable = False
    higher_is_better = False
    full_state_update = False

    def __init__(self, tpr_level: float = 0.95, **kwargs):
        super().__init__(**kwargs)
        self.tpr_level = tpr_level
        self.add_state("scores", default=[], dist_reduce_fx="cat")
        self.add_state("labels", default=[], dist_reduce_fx="cat")

    def update(self, scores: torch.Tensor, labels: torch.Tensor) -> None:
        self.scores.append(scores.detach().flatten().float())
        self.labels.append(labels.detach().flatten().long())

    def compute(self) -> torch.Tensor:
        return torch.tensor(fpr_at_tpr(dim_zero_cat(self.scores), dim_zero_cat(self.labels), self.tpr_level))
