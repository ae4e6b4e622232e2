import pytest
import torch
from torch.utils.flop_counter import FlopCounterMode

from datamodules.errors import DataError
from zoo.models.backbones.base import Backbone
from zoo.models.backbones.densenet import DenseNet
from zoo.models.backbones.matchnet import MatchNet
from zoo.models.backbones.resnet8 import ResNet8
from zoo.models.heads.hinge import HingeHead
from zoo.models.heads.metric import MetricHead
from zoo.models.module import DescriptorModule

BACKBONES = {"densenet": (DenseNet, 256), "matchnet": (MatchNet, 4096), "resnet8": (ResNet8, 256)}


@pytest.mark.parametrize("name", BACKBONES)
@pytest.mark.parametrize("in_channels", [1, 2])
def test_backbone_descriptor_sizes_and_gradients(name, in_channels):
    cls, size = BACKBONES[name]
    net = cls(in_channels=in_channels)
    x = torch.rand(3, in_channels, 64, 64, requires_grad=True)
    out = net(x)
    assert out.shape == (3, size)
    out.sum().backward()
    assert x.grad is not None and torch.isfinite(x.grad).all()
    assert torch.isfinite(net.eval()(torch.full((2, in_channels, 64, 64), -1.0))).all()  # an empty patch


def test_densenet_is_the_smallest_backbone():
    counts = {n: sum(p.numel() for p in cls(2).parameters()) for n, (cls, _) in BACKBONES.items()}
    assert counts["densenet"] < min(counts["matchnet"], counts["resnet8"])


def test_densenet_stem_stride_halves_the_flops_with_the_same_weights_and_descriptor():
    def flops(net: DenseNet) -> int:
        with FlopCounterMode(display=False) as counter:
            assert net.eval()(torch.rand(1, 4, 64, 64)).shape == (1, 256)
        return counter.get_total_flops()

    paper, strided = DenseNet(4), DenseNet(4, stem_stride=2)
    assert paper.state_dict().keys() == strided.state_dict().keys()
    assert 0.45 < flops(strided) / flops(paper) < 0.5
    with pytest.raises(DataError, match="backbone.stem_stride=3"):
        DenseNet(4, stem_stride=3)


def test_heads_score_and_loss():
    a, b = torch.randn(6, 256), torch.randn(6, 256)
    labels = torch.tensor([1, 0, 1, 0, 1, 0])
    metric = MetricHead(256, 2048)
    s, logits = metric.score(a, b), metric.logits(a, b)
    assert s.shape == (6,)  # the logit difference: sigmoid of it is P(match)
    torch.testing.assert_close(s.sigmoid(), logits.softmax(dim=1)[:, 1])
    assert metric.loss(a, b, labels).item() > 0
    hinge = HingeHead(256, 2048, margin=1.0)
    assert torch.allclose(hinge.score(a, b), -torch.linalg.vector_norm(a - b, dim=1))
    # a matching pair at distance 0 and a non-matching pair beyond the margin cost nothing
    same = torch.zeros(2, 256)
    far = torch.zeros(2, 256)
    far[1, 0] = 5.0
    assert hinge.loss(same, far, torch.tensor([1, 0])).item() == 0.0
    assert hinge.embed(torch.randn(4, 32, 8, 8)).shape == (4, 256)


@pytest.mark.parametrize("head", ["metric", "hinge"])
def test_siamese_weights_are_shared(head):
    module = DescriptorModule({"name": "densenet"}, {"name": head}).eval()
    assert sum(isinstance(m, Backbone) for m in module.modules()) == 1  # one tower for both patches
    x, y = torch.rand(4, 2, 64, 64), torch.rand(4, 2, 64, 64)
    with torch.no_grad():
        da, db = module.embed(torch.cat([x, y])).chunk(2)
        torch.testing.assert_close(da, module.embed(x))
        torch.testing.assert_close(db, module.embed(y))
        torch.testing.assert_close(module(x, y), module.head.score(module.embed(x), module.embed(y)))


def test_models_are_built_by_registered_name_only():
    with pytest.raises(DataError, match="backbone: unknown backbone 'os.system'; choose from densenet, matchnet"):
        DescriptorModule({"name": "os.system"}, {"name": "metric"})
    with pytest.raises(DataError, match="backbone: expected a mapping with a `name`"):
        DescriptorModule({"_target_": "zoo.models.backbones.densenet.DenseNet"}, {"name": "metric"})


@pytest.mark.parametrize("target", ["zoo.models.module.np.save", "torch.optim.sgd.torch.save", "torch.optim.adam",
                                    "os.system", "torch.save"])
def test_optimizer_targets_must_name_an_optimizer_class(target):
    with pytest.raises(DataError, match="optimizer: refusing to instantiate"):
        DescriptorModule({"name": "resnet8"}, {"name": "metric"}, optimizer={"_target_": target, "_partial_": True})
    with pytest.raises(DataError, match="scheduler: refusing to instantiate"):
        DescriptorModule({"name": "resnet8"}, {"name": "metric"}, scheduler={"_target_": target})


def test_hinge_models_have_no_unused_weights():
    module = DescriptorModule({"name": "densenet"}, {"name": "hinge"})
    module(torch.rand(2, 2, 64, 64), torch.rand(2, 2, 64, 64)).sum().backward()
    assert all(p.grad is not None for p in module.parameters())  # DDP needs every parameter used


def test_nested_targets_are_refused_at_any_depth():
    nested = {"_target_": "torch.optim.lr_scheduler.SequentialLR", "schedulers": [{"_target_": "os.system"}]}
    with pytest.raises(DataError, match="scheduler: refusing to instantiate"):
        DescriptorModule({"name": "resnet8"}, {"name": "metric"}, scheduler=nested)
    deep = {"_target_": "torch.optim.Adam", "betas": {"x": {"_target_": "os.system"}}}
    with pytest.raises(DataError, match="optimizer: refusing to instantiate"):
        DescriptorModule({"name": "resnet8"}, {"name": "metric"}, optimizer=deep)


@pytest.mark.parametrize("backbone,message", [({"name": "densenet", "bogus": 1}, "unexpected keyword argument 'bogus'"),
                                              ({"name": "densenet", "in_channels": 2}, "backbone.in_channels: set by the model"),
                                              ({"name": ["densenet"]}, "expected a mapping with a `name`")])
def test_bad_model_arguments_give_one_clear_line(backbone, message):
    with pytest.raises(DataError, match=message):
        DescriptorModule(backbone, {"name": "metric"})
    with pytest.raises(DataError, match=r"head.hidden=\[\]: the metric head needs at least one hidden layer"):
        DescriptorModule({"name": "resnet8"}, {"name": "metric", "hidden": []})
