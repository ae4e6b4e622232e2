import math

import pytest
import torch

from zoo.models.metrics import FPR95, fpr_at_tpr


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


def test_fpr_within_a_group_of_negatives_is_counted_at_the_overall_operating_point():
    # Positives 10..1; negatives 9.5 and 0.5 (group A), 8.5, 7.5, -1 (group B). TPR 0.95 needs all ten
    # positives (threshold 1): A has 9.5 above it (1 of 2), B has 8.5 and 7.5 (2 of 3); 3 of 5 overall.
    scores = torch.tensor([*range(10, 0, -1), 9.5, 0.5, 8.5, 7.5, -1.0], dtype=torch.float64)
    labels = torch.tensor([1] * 10 + [0] * 5)
    group_a = torch.tensor([False] * 10 + [True, True, False, False, False])
    assert fpr_at_tpr(scores, labels) == pytest.approx(3 / 5)
    assert fpr_at_tpr(scores, labels, within=group_a) == pytest.approx(1 / 2)
    assert fpr_at_tpr(scores, labels, within=~group_a) == pytest.approx(2 / 3)
    assert fpr_at_tpr(scores, labels, within=torch.ones(15, dtype=torch.bool)) == pytest.approx(3 / 5)
    assert math.isnan(fpr_at_tpr(scores, labels, within=labels.bool()))  # selects positives only


def test_fpr_within_groups_splits_fpr95_as_a_weighted_mean():
    # logit-like scores (not in [0, 1]): the threshold must be a score, whatever torchmetrics does with logits
    gen = torch.Generator().manual_seed(0)
    labels = torch.randint(0, 2, (2000,), generator=gen)
    scores = 4 * torch.randn(2000, generator=gen, dtype=torch.float64) + 3 * labels
    group = torch.rand(2000, generator=gen) < 0.2
    overall = fpr_at_tpr(scores, labels)
    assert fpr_at_tpr(scores, labels, within=torch.ones(2000, dtype=torch.bool)) == pytest.approx(overall)
    share = (group & (labels == 0)).sum() / (labels == 0).sum()
    parts = share * fpr_at_tpr(scores, labels, within=group) + (1 - share) * fpr_at_tpr(scores, labels, within=~group)
    assert float(parts) == pytest.approx(overall)


def test_large_logits_are_not_tied_and_no_positive_gives_nan():
    # a sigmoid would map 60, 50 and 40 to 1.0 in float64 and tie the negative at 40 with the positives
    assert fpr_at_tpr(torch.tensor([60.0, 50.0, 40.0, -1.0]), torch.tensor([1, 1, 0, 0]), tpr_level=0.5) == 0.0
    assert fpr_at_tpr(torch.tensor([60.0, 38.0, 40.0, -1.0]), torch.tensor([1, 1, 0, 0])) == 0.5  # 40 passes 38
    assert math.isnan(fpr_at_tpr(torch.tensor([1.0, 2.0]), torch.tensor([0, 0])))
