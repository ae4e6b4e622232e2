"""Matching metrics: FPR95 as a torchmetrics `Metric`, and its functional form.

FPR95 is the false-positive rate FP / (FP + TN) at the first threshold (scores descending) where the
true-positive rate reaches 0.95, as in HardNet's evaluation code. Scores are "higher = more alike":
the logit difference for the metric head (ranks as P(match)), minus the Euclidean distance for embeddings and handcrafted descriptors.
"""
from __future__ import annotations

import torch
from torchmetrics import Metric
from torchmetrics.functional.classification import binary_roc
from torchmetrics.utilities import dim_zero_cat


def fpr_at_tpr(scores: torch.Tensor, labels: torch.Tensor, tpr_level: float = 0.95) -> float:
    """False-positive rate at the first threshold whose true-positive rate reaches `tpr_level`."""
    scores, labels = torch.as_tensor(scores).flatten().double(), torch.as_tensor(labels).flatten().long()
    fpr, tpr, _ = binary_roc(scores, labels)
    return float(fpr[torch.nonzero(tpr >= tpr_level - 1e-12)[0, 0]])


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
