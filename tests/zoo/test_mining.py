"""In-batch hard negatives: the hardest candidate of another place, and the head's loss on it."""
import pytest
import torch

from datamodules.errors import DataError
from zoo.heads.hinge import HingeHead
from zoo.mining import MiningParams, hard_negative_loss, hardest_negatives
from zoo.module import DescriptorModule

# places: sequence index, world x, y, z
ANCHORS = torch.tensor([[0, 0.0, 0, 0], [0, 10.0, 0, 0], [1, 50.0, 0, 0]])
CANDIDATES = torch.tensor([[0, 0.5, 0, 0],    # 0.5 m from anchor 0: the same spot, never its negative
                           [1, 0.0, 0, 0],    # another sequence at the same coordinates: another place
                           [0, 10.0, 1, 0],   # 1 m from anchor 1
                           [0, 13.0, 0, 0],   # 3 m from anchor 1
                           [1, 50.0, 1.9, 0]])  # 1.9 m from anchor 2, same sequence


def test_the_hardest_negative_is_the_best_scored_candidate_of_another_place():
    scores = torch.tensor([[9.0, 1.0, 2.0, 3.0, 0.0],
                           [0.0, 1.0, 9.0, 2.0, 0.5],
                           [0.0, 0.0, 0.0, 1.0, 9.0]])
    rows, cols = hardest_negatives(scores, ANCHORS, CANDIDATES, min_distance=2.0)
    assert rows.tolist() == [0, 1, 2] and cols.tolist() == [3, 3, 3]
    rows, cols = hardest_negatives(scores, ANCHORS, CANDIDATES, min_distance=3.5)
    assert rows.tolist() == [0, 1, 2] and cols.tolist() == [3, 1, 3]


def test_an_anchor_without_a_candidate_of_another_place_is_left_out():
    rows, cols = hardest_negatives(torch.zeros(3, 1), ANCHORS, CANDIDATES[:1], min_distance=2.0)
    assert rows.tolist() == [1, 2] and cols.tolist() == [0, 0]


def test_the_loss_is_the_heads_loss_on_the_hardest_pairs_and_trains_only_those():
    head = HingeHead(descriptor_size=2, trunk_size=2, dim=2, margin=1.0)
    anchors = torch.tensor([[0.0, 0.0], [10.0, 0.0], [50.0, 0.0]], requires_grad=True)
    candidates = torch.tensor([[0.0, 0.0], [0.0, 0.5], [10.0, 0.0], [10.0, 0.8], [50.0, 3.0]], requires_grad=True)
    loss = hard_negative_loss(head, anchors, candidates, ANCHORS, CANDIDATES, min_distance=2.0)
    # hardest of another place: anchor 0 -> candidate 1 (0.5 away), anchor 1 -> 3 (0.8), anchor 2 -> 2 (40.0)
    torch.testing.assert_close(loss, torch.tensor((0.5 + 0.2 + 0.0) / 3))
    loss.backward()
    assert candidates.grad[[0, 2, 4]].abs().sum() == 0 and candidates.grad[[1, 3]].abs().sum() > 0
    nobody = hard_negative_loss(head, anchors, candidates[:1], ANCHORS, CANDIDATES[:1], min_distance=100.0)
    assert nobody == 0


def test_bad_values_name_the_key():
    with pytest.raises(DataError, match="mining: weight=-1"):
        MiningParams(weight=-1)


def test_training_batches_without_places_are_refused_while_mining():
    module = DescriptorModule({"name": "resnet8"}, {"name": "hinge"})
    module.log = lambda *args, **kwargs: None  # no trainer attached
    batch = (torch.rand(2, 2, 2, 64, 64), torch.rand(2, 2, 2, 64, 64), torch.tensor([[1, 0], [1, 0]]))
    with pytest.raises(DataError, match="carry no places"):
        module.training_step(batch, 0)
    module.mining = MiningParams(weight=0.0)
    assert torch.isfinite(module.training_step(batch, 0))
