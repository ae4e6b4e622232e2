"""The towers backbone: one backbone per channel group (scale), features side by side."""
import re

import pytest
import torch

from datamodules.errors import DataError
from zoo.models.backbones.densenet import DenseNet
from zoo.models.backbones.towers import Towers
from zoo.models.module import DescriptorModule


def test_each_tower_sees_only_its_scale_and_is_the_plain_backbone():
    torch.manual_seed(0)
    net = Towers(in_channels=4, scales=2).eval()
    x = torch.rand(3, 4, 64, 64)
    out = net(x)
    assert out.shape == (3, 512)
    for i in range(2):  # tower i, as a DenseNet of its own, on the scale's two channels
        alone = DenseNet(in_channels=2).eval()
        alone.trunk.load_state_dict(net.trunk.parts[i].state_dict())
        alone.last.load_state_dict(net.last.parts[i].state_dict())
        torch.testing.assert_close(out[:, 256 * i:256 * (i + 1)], alone(x[:, 2 * i:2 * (i + 1)]))
    y = x.clone()
    y[:, 2:] = torch.rand(3, 2, 64, 64)  # another second scale: the first tower's half does not move
    torch.testing.assert_close(net(y)[:, :256], out[:, :256])
    assert not torch.allclose(net(y)[:, 256:], out[:, 256:])


def test_the_towers_have_their_own_weights_and_both_learn():
    module = DescriptorModule({"name": "towers", "tower": {"name": "resnet8"}}, {"name": "hinge"}, 4)
    first, second = module.backbone.trunk.parts
    assert not any(p is q for p in first.parameters() for q in second.parameters())
    a, b = torch.rand(2, 4, 64, 64), torch.rand(2, 4, 64, 64)
    module.head.loss(*module.embed(torch.cat([a, b])).chunk(2), torch.tensor([1, 0])).backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in (*first.parameters(), *second.parameters())
               if p.dim() > 1)


def test_the_model_gives_one_tower_per_scale():
    module = DescriptorModule({"name": "towers"}, {"name": "metric"}, 6, channels=["depth", "intensity"])
    assert len(module.backbone.trunk.parts) == 3 and module.descriptor_size == 3 * 256
    one_channel = DescriptorModule({"name": "towers"}, {"name": "hinge"}, 2, channels=["depth"])
    assert len(one_channel.backbone.trunk.parts) == 2
    data = {"channels": ["depth"], "patch": {"scales": [1.0, 1.5, 2.0]}}  # a checkpoint's record wins
    assert len(DescriptorModule({"name": "towers"}, {"name": "metric"}, 3, data=data).backbone.trunk.parts) == 3


@pytest.mark.parametrize("backbone,in_channels,message", [
    ({"name": "towers"}, 2, "backbone=towers: one tower per scale of data.patch.scales, but the patch has 1 scale"),
    ({"name": "towers", "scales": 3}, 4, "backbone.scales: set by the model (from the data or the backbone)"),
    ({"name": "towers", "tower": {"name": "densenet", "in_channels": 3}}, 4, "backbone.tower.in_channels: set by"),
    ({"name": "towers", "tower": {"name": "towers"}}, 4, "backbone.tower.name=towers"),
    ({"name": "towers", "tower": {"name": "nope"}}, 4, "backbone.tower: unknown backbone 'nope'"),
    ({"name": "towers", "tower": {"name": "densenet", "depth": 3}}, 4,
     "backbone.tower 'densenet': got an unexpected keyword argument 'depth'; see conf/backbone/densenet.yaml"),
])
def test_bad_towers_give_one_clear_line(backbone, in_channels, message):
    with pytest.raises(DataError, match=re.escape(message)):
        DescriptorModule(backbone, {"name": "metric"}, in_channels)


def test_channels_that_do_not_split_into_the_scales_are_refused():
    with pytest.raises(DataError, match="5 input channels do not split into 2 scales"):
        Towers(in_channels=5, scales=2)


NO_DROPOUT = {"name": "towers", "tower": {"name": "densenet", "dropout": 0.0}}  # training steps comparable


def _tower_alone(module: DescriptorModule, i: int) -> DescriptorModule:
    """Tower i of a `head=towers` model as a single-scale model of its own (a DenseNet and a metric head)."""
    alone = DescriptorModule(NO_DROPOUT["tower"], {"name": "metric"}, 2)
    alone.backbone.trunk.load_state_dict(module.backbone.trunk.parts[i].state_dict())
    alone.backbone.last.load_state_dict(module.backbone.last.parts[i].state_dict())
    alone.head.load_state_dict(module.head.heads[i].state_dict())
    return alone


def test_a_head_per_tower_scores_and_trains_as_separate_models_would():
    torch.manual_seed(0)
    module = DescriptorModule(NO_DROPOUT, {"name": "towers"}, 4)
    alone = [_tower_alone(module, i) for i in range(2)]
    a, b, y = torch.rand(6, 4, 64, 64), torch.rand(6, 4, 64, 64), torch.tensor([1, 0, 1, 0, 1, 0])
    with torch.no_grad():  # eval: the score is the sum of the single-scale models' scores
        expected = sum(m.eval()(a[:, 2 * i:2 * i + 2], b[:, 2 * i:2 * i + 2]) for i, m in enumerate(alone))
        torch.testing.assert_close(module.eval()(a, b), expected)
        da, db = module.embed(torch.cat([a, b])).chunk(2)
        torch.testing.assert_close(module.head.pairwise(da, db).diagonal(), module.head.score(da, db))
    module.train().head.loss(*module.embed(torch.cat([a, b])).chunk(2), y).backward()
    for i, m in enumerate(alone):  # training: each tower gets the gradient of its own model's loss, no other
        m.train().head.loss(*m.embed(torch.cat([a[:, 2 * i:2 * i + 2], b[:, 2 * i:2 * i + 2]])).chunk(2), y).backward()
        ours = [*module.backbone.trunk.parts[i].parameters(), *module.backbone.last.parts[i].parameters(),
                *module.head.heads[i].parameters()]
        theirs = [*m.backbone.trunk.parameters(), *m.backbone.last.parameters(), *m.head.parameters()]
        for p, q in zip(ours, theirs, strict=True):
            torch.testing.assert_close(p.grad, q.grad, atol=1e-5, rtol=1e-4)


def test_a_head_per_tower_of_hinge_heads_embeds_each_towers_trunk():
    torch.manual_seed(0)
    module = DescriptorModule({"name": "towers"}, {"name": "towers", "head": {"name": "hinge"}}, 4).eval()
    x = torch.rand(3, 4, 64, 64)
    with torch.no_grad():
        out = module.embed(x)
        for i in range(2):  # tower i's head on tower i's trunk features of scale i's channels
            own = module.head.heads[i].embed(module.backbone.trunk.parts[i](x[:, 2 * i:2 * i + 2].contiguous()))
            torch.testing.assert_close(out[:, 256 * i:256 * (i + 1)], own)
    assert out.shape == (3, 512) and module.descriptor_size == 512
    assert module.name == "Towers[DenseNet]+TowersHead[HingeHead]"


@pytest.mark.parametrize("backbone,head,message", [
    ({"name": "densenet"}, {"name": "towers"}, "head=towers: one head per tower of backbone=towers, but the backbone"),
    ({"name": "towers"}, {"name": "towers", "head": {"name": "towers"}}, "head.head.name=towers"),
    ({"name": "towers"}, {"name": "towers", "towers": 3}, "head.towers: set by the model"),
    ({"name": "towers"}, {"name": "towers", "head": {"name": "metric", "dim": 3}},
     "head.head 'metric': got an unexpected keyword argument 'dim'"),
])
def test_bad_heads_per_tower_give_one_clear_line(backbone, head, message):
    in_channels = 4 if backbone["name"] == "towers" else 2
    with pytest.raises(DataError, match=re.escape(message)):
        DescriptorModule(backbone, head, in_channels)
