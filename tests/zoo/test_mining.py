"""In-batch hard negatives: the hardest candidate of another place, and the head's loss on it."""
import pytest
import torch

from datamodules.batches import Pairs, PlacedPairs, PositivePairs
from datamodules.errors import DataError
from zoo.models.heads.hinge import HingeHead
from zoo.models.heads.towers import TowersHead
from zoo.models.mining import (MiningParams, _hard_negative_loss, _other_side_negative_loss,
                               hard_negative_loss, hardest_negatives, mined_loss, shuffled_negatives)
from zoo.models.module import DescriptorModule

# places: sequence, track, world x, y, z (mm)
ANCHORS = torch.tensor([[0, 0, 0, 0, 0], [0, 1, 10_000, 0, 0], [1, 2, 50_000, 0, 0]])
CANDIDATES = torch.tensor([[0, 3, 500, 0, 0],        # 0.5 m from anchor 0: the same spot, never its negative
                           [1, 4, 0, 0, 0],          # another sequence at the same coordinates: another place
                           [0, 5, 10_000, 1000, 0],  # 1 m from anchor 1
                           [0, 6, 13_000, 0, 0],     # 3 m from anchor 1
                           [1, 2, 50_000, 1900, 0]])  # anchor 2's own track (its positive partner), 1.9 m away


def test_the_hardest_negative_is_the_best_scored_candidate_of_another_place():
    scores = torch.tensor([[9.0, 1.0, 2.0, 3.0, 0.0],
                           [0.0, 1.0, 9.0, 2.0, 0.5],
                           [0.0, 0.0, 0.0, 1.0, 9.0]])
    rows, cols = hardest_negatives(scores, ANCHORS, CANDIDATES, min_distance=2.0)
    assert rows.tolist() == [0, 1, 2] and cols.tolist() == [3, 3, 3]
    rows, cols = hardest_negatives(scores, ANCHORS, CANDIDATES, min_distance=3.5)
    assert rows.tolist() == [0, 1, 2] and cols.tolist() == [3, 1, 3]
    rows, cols = hardest_negatives(scores, ANCHORS, CANDIDATES, min_distance=0.0)  # own track still left out
    assert rows.tolist() == [0, 1, 2] and cols.tolist() == [0, 2, 3]


def test_an_anchor_without_a_candidate_of_another_place_is_left_out():
    rows, cols = hardest_negatives(torch.zeros(3, 1), ANCHORS, CANDIDATES[:1], min_distance=2.0)
    assert rows.tolist() == [1, 2] and cols.tolist() == [0, 0]


def test_shuffled_negatives_pair_each_a_with_another_items_b_of_another_place():
    # items' places: a and b of a positive pair share a track; item 3's b lies 1 m from item 0's a
    places_a = torch.tensor([[0, 0, 0, 0, 0], [0, 1, 10_000, 0, 0], [0, 2, 20_000, 0, 0], [1, 3, 0, 0, 0]])
    places_b = torch.tensor([[0, 0, 100, 0, 0], [0, 1, 10_100, 0, 0], [0, 2, 20_100, 0, 0], [0, 3, 1000, 0, 0]])
    shifts = set()
    for seed in range(20):
        torch.manual_seed(seed)
        rows, cols = shuffled_negatives(places_a, places_b, min_distance=2.0)
        shift = {int(s) for s in (cols - rows) % 4}
        assert len(shift) == 1 and 0 not in shift  # one shift per batch, never an item's own b
        expected = [i for i in range(4) if not (i == 0 and (i + next(iter(shift))) % 4 == 3)]
        assert rows.tolist() == expected  # all items but 0 when paired with item 3's b, 1 m away
        shifts |= shift
    assert shifts == {1, 2, 3}
    none = shuffled_negatives(places_a[:1], places_b[:1], min_distance=2.0)
    assert [len(x) for x in none] == [0, 0]


def _descriptors():
    anchors = torch.tensor([[0.0, 0.0], [10.0, 0.0], [50.0, 0.0]], requires_grad=True)
    candidates = torch.tensor([[0.0, 0.0], [0.0, 0.5], [10.0, 0.0], [10.0, 0.8], [50.0, 3.0]], requires_grad=True)
    return anchors, candidates


def test_the_loss_is_the_heads_loss_on_the_hardest_pairs_and_trains_only_those():
    head = HingeHead(descriptor_size=2, trunk_size=2, dim=2, margin=1.0)
    anchors, candidates = _descriptors()
    loss = hard_negative_loss(head, anchors, candidates, ANCHORS, CANDIDATES, min_distance=2.0)
    # hardest of another place: anchor 0 -> candidate 1 (0.5 away), anchor 1 -> 3 (0.8), anchor 2 -> 2 (40.0)
    torch.testing.assert_close(loss, torch.tensor((0.5 + 0.2 + 0.0) / 3))
    loss.backward()
    assert candidates.grad[[0, 2, 4]].abs().sum() == 0 and candidates.grad[[1, 3]].abs().sum() > 0


def test_blocks_of_anchors_choose_as_one_block(monkeypatch):
    head = HingeHead(descriptor_size=2, trunk_size=2, dim=2, margin=100.0)
    whole = hard_negative_loss(head, *_descriptors(), ANCHORS, CANDIDATES, min_distance=2.0)
    for pairs in (1, 10):  # blocks of one anchor; of two, the last one short
        monkeypatch.setattr("zoo.models.mining.BLOCK_PAIRS", pairs)
        torch.testing.assert_close(hard_negative_loss(head, *_descriptors(), ANCHORS, CANDIDATES, min_distance=2.0),
                                   whole)


def test_no_anchor_with_a_candidate_of_another_place_gives_zero_in_the_graph():
    head = HingeHead(descriptor_size=2, trunk_size=2, dim=2, margin=100.0)
    anchors, candidates = _descriptors()
    loss = hard_negative_loss(head, anchors[:1], candidates[:1], ANCHORS[:1], CANDIDATES[:1], min_distance=2.0)
    assert loss == 0 and loss.requires_grad
    loss.backward()
    assert (anchors.grad == 0).all()
    assert hard_negative_loss(head, anchors[:0], candidates, ANCHORS[:0], CANDIDATES, min_distance=2.0) == 0


def _sides():
    """Three positive pairs and a negative one (a3, b3): descriptors, places and which are positive. a3 lies
    0.2 from a0, on a0's side; b3 1 m from a1, never its negative."""
    da = torch.tensor([[0.0, 0.0], [10.0, 0.0], [50.0, 0.0], [0.0, 0.2]])
    db = torch.tensor([[0.0, 0.5], [10.0, 0.3], [50.0, 0.1], [10.0, 0.9]])
    places_a = torch.tensor([[0, 0, 0, 0, 0], [0, 1, 10_000, 0, 0], [0, 2, 50_000, 0, 0], [1, 3, 0, 0, 0]])
    places_b = torch.tensor([[0, 0, 0, 0, 50], [0, 1, 10_000, 0, 50], [0, 2, 50_000, 0, 50], [0, 4, 11_000, 0, 0]])
    return da, db, places_a, places_b, torch.tensor([True, True, True, False])


def test_other_side_candidates_are_the_b_of_an_a_and_the_a_of_a_b():
    head = HingeHead(descriptor_size=2, trunk_size=2, dim=2, margin=100.0)  # every chosen pair adds 100 - distance
    da, db, places_a, places_b, positive = _sides()
    params = MiningParams(min_distance=2.0)
    loss = mined_loss(head, da, db, places_a, places_b, positive, params)
    # a0 -> b1, a1 -> b0, a2 -> b1; b0 -> a3 (another sequence), b1 -> a3, b2 -> a1; anchors only of positives
    rows, cols = [0, 1, 2, 3, 3, 1], [1, 0, 1, 0, 1, 2]
    torch.testing.assert_close(loss, head.loss(da[rows], db[cols], torch.zeros(6)))
    every = mined_loss(head, da, db, places_a, places_b, positive, MiningParams(candidates="all"))
    both = torch.tensor([0, 1, 2, 4, 5, 6])
    expected = hard_negative_loss(head, torch.cat([da, db])[both], torch.cat([da, db]),
                                  torch.cat([places_a, places_b])[both], torch.cat([places_a, places_b]), 2.0)
    torch.testing.assert_close(every, expected)
    assert every > loss  # a0 -> a3 (0.2 away) among every patch
    none = mined_loss(head, da.requires_grad_(), db, places_a, places_b, torch.zeros(4, dtype=torch.bool), params)
    assert none == 0 and none.requires_grad  # no anchors: zero, in the graph


def test_a_head_per_tower_mines_the_other_side_per_tower():
    head = TowersHead(descriptor_size=4, trunk_size=4, towers=2,
                      head={"name": "hinge", "hidden": [], "dim": 2, "margin": 100.0})
    single = HingeHead(descriptor_size=2, trunk_size=2, dim=2, margin=100.0)
    da, db, places_a, places_b, positive = _sides()
    other_a = torch.tensor([[0.0, 0.0], [30.0, 0.0], [50.0, 0.0], [40.0, 0.0]])  # tower 1: a1 near b2, not b0
    both_a, both_b = torch.cat([da, other_a], 1), torch.cat([db, db], 1)
    params = MiningParams()
    loss = mined_loss(head, both_a, both_b, places_a, places_b, positive, params)
    expected = sum(mined_loss(single, a, db, places_a, places_b, positive, params) for a in (da, other_a))
    torch.testing.assert_close(loss, expected)
    joint = _other_side_negative_loss(head, both_a, both_b, places_a, places_b, positive, 2.0)  # by the summed score
    assert not torch.isclose(loss, joint)


def test_bad_values_name_the_key():
    with pytest.raises(DataError, match="mining: weight=-1"):
        MiningParams(weight=-1)
    with pytest.raises(DataError, match="mining.candidates='near': use one of other_side, all"):
        MiningParams(candidates="near")


def test_training_batches_without_places_are_refused_while_mining():
    module = DescriptorModule({"name": "resnet8"}, {"name": "hinge"})
    module.log = lambda *args, **kwargs: None  # no trainer attached
    batch = Pairs(torch.rand(2, 2, 2, 64, 64), torch.rand(2, 2, 2, 64, 64), torch.tensor([[1, 0], [1, 0]]))
    with pytest.raises(DataError, match="carry no places"):
        module.training_step(batch, 0)
    module.mining = MiningParams(weight=0.0)
    assert torch.isfinite(module.training_step(batch, 0))


@pytest.mark.parametrize("candidates, hard", [("all", 0.7 + 0.8), ("other_side", 0.8)])
def test_a_training_step_adds_the_weighted_loss_of_the_hardest_negatives_of_its_batch(candidates, hard):
    module = DescriptorModule({"name": "resnet8"}, {"name": "hinge", "margin": 1.0},
                              mining={"weight": 0.5, "candidates": candidates})
    module.log = lambda *args, **kwargs: None
    module.embed = lambda x: x[:, 0, 0, :2]  # the descriptor: two pixels of each patch
    # two items (positive pair, negative pair); descriptors and places (sequence, track, mm) of a, then b
    desc_a = [[[0, 0], [0, 0.05]], [[20, 0], [0, 0.3]]]
    desc_b = [[[0, 0.1], [9, 0]], [[20, 0.2], [30, 0]]]
    place_a = [[[0, 0, 0, 0, 0], [0, 1, 1000, 0, 0]], [[0, 3, 200_000, 0, 0], [1, 4, 0, 0, 0]]]
    place_b = [[[0, 0, 0, 0, 50], [0, 2, 100_000, 0, 0]], [[0, 3, 200_000, 0, 50], [0, 5, 300_000, 0, 0]]]
    a, b = (torch.zeros(2, 2, 2, 64, 64) for _ in range(2))
    a[:, :, 0, 0, :2], b[:, :, 0, 0, :2] = torch.tensor(desc_a), torch.tensor(desc_b)
    batch = PlacedPairs(a, b, torch.tensor([[1, 0], [1, 0]]), torch.tensor(place_a), torch.tensor(place_b))
    mined = module.training_step(batch, 0)
    module.mining = MiningParams(weight=0.0)
    # hardest of another place: item 0's a -> item 1's negative a (0.3 away; its own negative a, 0.05 away,
    # lies 1 m off in the same sequence) among every patch, a b farther than the margin among the other side;
    # item 0's b -> item 1's negative a (0.2) either way; item 1's a and b -> nothing within the margin
    torch.testing.assert_close(mined - module.training_step(batch, 0), torch.tensor(0.5 * hard / 4))


def test_a_batch_of_positive_pairs_alone_trains_on_shuffled_negatives_too():
    module = DescriptorModule({"name": "resnet8"}, {"name": "hinge", "margin": 1.0}, mining={"weight": 0.0})
    module.log = lambda *args, **kwargs: None
    module.embed = lambda x: x[:, 0, 0, :2]
    a, b = torch.zeros(2, 1, 2, 64, 64), torch.zeros(2, 1, 2, 64, 64)
    a[:, 0, 0, 0, :2] = torch.tensor([[0.0, 0.0], [5.0, 0.0]])
    b[:, 0, 0, 0, :2] = torch.tensor([[0.0, 0.3], [0.0, 0.6]])  # item 1's b lies 0.6 from item 0's a
    places = torch.tensor([[[0, 0, 0, 0, 0]], [[0, 1, 50_000, 0, 0]]])
    batch = PositivePairs(a, b, torch.ones(2, 1, dtype=torch.long), places, places)
    # two items: the shift is 1, so the negatives are (a0, b1) and (a1, b0)
    head = module.head
    da, db = a[:, 0, 0, 0, :2], b[:, 0, 0, 0, :2]
    expected = head.loss(torch.cat([da, da]), torch.cat([db, db[[1, 0]]]), torch.tensor([1, 1, 0, 0]))
    torch.testing.assert_close(module.training_step(batch, 0), expected)
    # the same pairs as labelled pairs: no negatives drawn from the batch
    plain = module.training_step(Pairs(a, b, torch.ones(2, 1, dtype=torch.long)), 0)
    torch.testing.assert_close(plain, head.loss(da, db, torch.tensor([1, 1])))


def test_a_head_per_tower_mines_each_towers_own_hardest_negatives():
    head = TowersHead(descriptor_size=4, trunk_size=4, towers=2, head={"name": "hinge", "hidden": [], "dim": 2})
    anchors, candidates = _descriptors()
    # tower 1: candidate 0 is far from anchor 0 and 4 near anchor 1, so the two towers choose differently
    other = torch.tensor([[5.0, 0.0], [0.0, 0.3], [10.0, 0.9], [10.0, 5.0], [10.0, 0.2]])
    both_a, both_c = torch.cat([anchors, anchors], 1), torch.cat([candidates, other], 1)
    loss = hard_negative_loss(head, both_a, both_c, ANCHORS, CANDIDATES, min_distance=2.0)
    single = HingeHead(descriptor_size=2, trunk_size=2, dim=2, margin=1.0)
    expected = sum(hard_negative_loss(single, anchors, c, ANCHORS, CANDIDATES, 2.0) for c in (candidates, other))
    torch.testing.assert_close(loss, expected)
    joint = _hard_negative_loss(head, both_a, both_c, ANCHORS, CANDIDATES, min_distance=2.0)  # by the summed score
    assert not torch.isclose(loss, joint)
