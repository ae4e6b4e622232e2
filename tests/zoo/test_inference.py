import numpy as np
import pytest
import torch
from torch import nn

from datamodules.patches import decode
from zoo.descriptors.inference import CompiledGraph, inference_graph
from zoo.descriptors.learned import LearnedDescriptor
from zoo.models.checkpoints import default_data_info
from zoo.models.module import DescriptorModule

MODELS = [*((b, h) for b in ("densenet", "matchnet", "resnet8", "towers") for h in ("metric", "hinge")),
          ("towers", "towers")]


def trained_like(backbone: str, head: str) -> DescriptorModule:
    """A model whose BatchNorms hold non-trivial statistics and affine weights, as after training."""
    torch.manual_seed(0)
    data = default_data_info()
    if backbone == "towers":  # one per scale: two scales
        data["patch"] = {**data["patch"], "scales": [1.0, 1.5]}
    module = DescriptorModule({"name": backbone}, {"name": head}, 2 * len(data["patch"].get("scales", [1])), data=data)
    for bn in (m for m in module.modules() if isinstance(m, nn.BatchNorm2d)):
        bn.running_mean.uniform_(-0.5, 0.5)
        bn.running_var.uniform_(0.5, 2.0)
        nn.init.uniform_(bn.weight, 0.5, 1.5)
        nn.init.uniform_(bn.bias, -0.2, 0.2)
    return module.eval()


def patches(n: int = 16, channels: int = 2) -> torch.Tensor:
    x = torch.rand(n, channels, 64, 64)
    x[x < 0.7] = -1.0  # mostly empty voxels, like real patches
    return x


@pytest.mark.parametrize("backbone,head", MODELS)
def test_the_inference_graph_gives_the_training_modules_descriptors(backbone, head):
    module = trained_like(backbone, head)
    x = patches(channels=module.hparams.in_channels)
    with torch.no_grad():
        reference = module.embed(x)
        fp32 = inference_graph(module)(x.contiguous(memory_format=torch.channels_last))
        bf16 = inference_graph(module, torch.bfloat16)(x.to(torch.bfloat16)).float()
    norms = [sum(isinstance(m, nn.BatchNorm2d) for m in net.modules()) for net in (module, inference_graph(module))]
    if backbone in ("densenet", "towers"):  # the DenseNet stem's BatchNorms follow convolutions: folded
        assert norms[1] == norms[0] - 2 * (2 if backbone == "towers" else 1)
    torch.testing.assert_close(fp32, reference, atol=1e-4, rtol=1e-4)
    scale = reference.abs().max().item()
    assert (bf16 - reference).abs().max().item() < 0.05 * scale  # bf16: 8 bits of mantissa


def test_descriptors_of_a_learned_descriptor_follow_its_precision():
    module = trained_like("densenet", "metric")
    codes = np.random.default_rng(0).integers(0, 256, (70, 2, 64, 64), dtype=np.uint8)  # > one batch of 64
    fp32 = LearnedDescriptor(module, "m", precision="fp32").embed_codes(codes)
    bf16 = LearnedDescriptor(module, "m", precision="bf16").embed_codes(codes)
    with torch.no_grad():
        reference = module.embed(torch.from_numpy(decode(codes))).numpy()
    np.testing.assert_allclose(fp32, reference, atol=1e-4, rtol=1e-4)
    assert np.abs(bf16 - reference).max() < 0.05 * np.abs(reference).max()
    assert np.abs(bf16 - reference).max() > 0  # really in bf16


@pytest.mark.slow  # torch.compile: ~20 s on 2 cores
def test_the_compiled_graph_pads_short_batches_and_matches():
    module = trained_like("densenet", "metric")
    graph = inference_graph(module)
    compiled = CompiledGraph(graph, batch=8)
    x = patches(5).contiguous(memory_format=torch.channels_last)
    with torch.no_grad():
        torch.testing.assert_close(compiled(x), graph(x), atol=1e-4, rtol=1e-4)
        assert compiled(patches(8)).shape == (8, 256)
    assert compiled.compiled is not graph  # compiled, not the fallback
    with pytest.raises(ValueError, match="at most batch=8"):
        compiled(patches(9))
