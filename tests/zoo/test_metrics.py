import pytest
import torch

from zoo.metrics import FPR95, fpr_at_tpr


def test_fpr95_on_a_hand_built_list():
    # 20 positives, 10 negatives. Sorted by score, the 19th positive (TPR 0.95) comes after 3 negatives.
    pos = torch.arange(20, dtype=torch.float64)  # scores 0..19
    pos[:2] = torch.tensor([-5.0, -6.0])          # two positives score low
    neg = torch.tensor([-1.0, -2.0, -3.0, -10, -11, -12, -13, -14, -15, -16])
    scores = torch.cat([pos, neg])
    labels = torch.cat([torch.ones(20), torch.zeros(10)])
    # Descending: 19..2 (18 positives), -1 -2 -3 (3 negatives), -5 (19th positive): TPR 0.95, FPR 3/10.
    assert fpr_at_tpr(scores, labels) == pytest.approx(0.3)


def test_fpr95_metric_accumulates_batches():
    scores = torch.tensor([0.9, 0.8, 0.7, 0.6, 0.5, 0.4])
    labels = torch.tensor([1, 0, 1, 1, 0, 0])
    metric = FPR95()
    metric.update(scores[:3], labels[:3])
    metric.update(scores[3:], labels[3:])
    assert metric.compute().item() == pytest.approx(fpr_at_tpr(scores, labels)) == pytest.approx(1 / 3)


def test_perfect_separation_has_zero_fpr95():
    assert fpr_at_tpr(torch.tensor([3.0, 2.0, -1.0]), torch.tensor([1, 1, 0])) == 0.0
