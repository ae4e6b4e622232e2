import threading

import numpy as np
import pytest
import torch
from torch import nn

from datamodules.errors import DataError
from datamodules.patches import decode
from zoo.descriptors import onnx
from zoo.descriptors.inference import CompiledGraph, inference_graph, inference_plan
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
    codes = np.random.default_rng(0).integers(0, 256, (70, 2, 64, 64), dtype=np.uint8)  # > one batch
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
    codes = np.random.default_rng(0).integers(0, 256, (40, 2, 64, 64), dtype=np.uint8)
    one = LearnedDescriptor(module, "m", "cpu", precision="fp32", batch=8, workers=1, backend="torch")
    workers = LearnedDescriptor(module, "m", "cpu", precision="fp32", batch=8, workers=2, compile=True)
    np.testing.assert_allclose(workers.embed_codes(codes), one.embed_codes(codes), atol=1e-4, rtol=1e-4)


def test_workers_give_one_workers_descriptors_and_leave_the_thread_count_as_it_was():
    module = trained_like("densenet", "metric")
    codes = np.random.default_rng(0).integers(0, 256, (70, 2, 64, 64), dtype=np.uint8)  # 3 batches, the last short
    one = LearnedDescriptor(module, "m", precision="fp32", batch=32, workers=1).embed_codes(codes)
    threads = torch.get_num_threads()
    two = LearnedDescriptor(module, "m", precision="fp32", batch=32, workers=2).embed_codes(codes)
    np.testing.assert_allclose(two, one, atol=1e-5, rtol=1e-5)
    assert torch.get_num_threads() == threads  # the caller's own count (the workers set only theirs) ...
    seen = []
    thread = threading.Thread(target=lambda: seen.append(torch.get_num_threads()))
    thread.start()
    thread.join()
    assert seen == [threads]  # ... and the count a new thread takes, which the workers' setting changed


def test_the_plan_follows_the_cpu_and_takes_overrides():
    cpu = torch.device("cpu")
    plan = inference_plan(cpu)
    if plan.precision == "fp32":  # no bfloat16 units: a single-threaded worker per thread
        assert (plan.batch, plan.workers) == (32, torch.get_num_threads())
    else:
        assert (plan.batch, plan.workers) == (64, 1)
    assert inference_plan(cpu, "fp32", batch=8, workers=3) == type(plan)("fp32", 8, 3)
    with pytest.raises(DataError, match="backend='tensorrt': choose from torch, onnxruntime"):
        inference_plan(cpu, backend="tensorrt")
    with pytest.raises(DataError, match="onnxruntime' runs fp32"):
        inference_plan(cpu, "bf16", backend="onnxruntime")
    with pytest.raises(DataError, match="workers=0: both must be >= 1"):
        inference_plan(cpu, workers=0)
    with pytest.raises(DataError, match="not compiled by torch: drop compile=True"):
        inference_plan(cpu, "fp32", backend="onnxruntime", compile=True)
    if plan.precision == "fp32":  # bf16 asked of a CPU without bfloat16 units
        with pytest.warns(UserWarning, match="emulated: several times slower"):
            assert inference_plan(cpu, "bf16").precision == "bf16"


def test_the_onnxruntime_backend_gives_the_torch_graphs_descriptors_and_caches_its_export(tmp_path, monkeypatch):
    pytest.importorskip("onnxruntime", reason="backend='onnxruntime' needs the extra: pip install '.[export]'")
    pytest.importorskip("onnxscript", reason="exporting to ONNX needs the extra: pip install '.[export]'")
    monkeypatch.setenv("ZOO_CACHE_DIR", str(tmp_path))
    module = trained_like("resnet8", "hinge")  # a backbone that runs fp32 through ONNX Runtime by default
    codes = np.random.default_rng(1).integers(0, 256, (40, 2, 64, 64), dtype=np.uint8)
    torch_path = LearnedDescriptor(module, "m", "cpu", precision="fp32", backend="torch").embed_codes(codes)
    ort = LearnedDescriptor(module, "m", "cpu", backend="onnxruntime", batch=16)
    assert ort.plan.backend == "onnxruntime" and ort.precision == "fp32"
    np.testing.assert_allclose(ort.embed_codes(codes), torch_path, atol=1e-4, rtol=1e-4)
    [cached] = (tmp_path / "onnx").glob("*.onnx")

    def no_export(*args, **kwargs):
        raise AssertionError("exported again")

    with monkeypatch.context() as m:
        m.setattr(onnx, "export_onnx", no_export)
        again = LearnedDescriptor(module, "m", "cpu", batch=16)  # the default here, from the cache
    assert again.plan.backend == ("onnxruntime" if again.precision == "fp32" else "torch")
    np.testing.assert_allclose(again.embed_codes(codes), torch_path, atol=1e-4, rtol=1e-4)
    cached.write_bytes(b"not a model")  # a damaged entry is exported again
    repaired = LearnedDescriptor(module, "m", "cpu", backend="onnxruntime", batch=16)
    np.testing.assert_allclose(repaired.embed_codes(codes), torch_path, atol=1e-4, rtol=1e-4)
    assert cached.stat().st_size > 1000


def test_backbones_faster_through_onnxruntime_default_to_it_in_fp32():
    pytest.importorskip("onnxruntime", reason="backend='onnxruntime' needs the extra: pip install '.[export]'")
    cpu = torch.device("cpu")
    fp32 = inference_plan(cpu).precision == "fp32"  # no bfloat16 units here
    assert inference_plan(cpu, "fp32", fp32_backend="onnxruntime").backend == ("onnxruntime" if fp32 else "torch")
    assert inference_plan(cpu, "fp32", compile=True, fp32_backend="onnxruntime").backend == "torch"
    assert inference_plan(cpu, "bf16", fp32_backend="onnxruntime").backend == "torch"
    assert inference_plan(cpu, "fp32", backend="torch", fp32_backend="onnxruntime").backend == "torch"
    assert trained_like("resnet8", "hinge").backbone.fp32_backend == "onnxruntime"
    assert trained_like("densenet", "metric").backbone.fp32_backend == "torch"


def test_the_export_cache_tells_networks_apart_that_differ_only_in_a_layer():
    pytest.importorskip("onnxscript", reason="exporting to ONNX needs the extra: pip install '.[export]'")
    graphs = []
    for stride in (1, 2):
        torch.manual_seed(0)  # the same weights: a stride changes no weight and no line of the traced code
        module = DescriptorModule({"name": "densenet", "stem_stride": stride}, {"name": "hinge"},
                                  data=default_data_info()).eval()
        graphs.append(inference_graph(module, torch.float32))
    assert graphs[0].code == graphs[1].code
    example = torch.zeros(4, 2, 64, 64)
    assert onnx.graph_key(graphs[0], example) != onnx.graph_key(graphs[1], example)
