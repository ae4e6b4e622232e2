"""Exported graphs (TorchScript, ONNX) give the eager model's outputs, for every backbone x head."""
import json
import subprocess
import sys

import numpy as np
import pytest
import torch

from tests.conftest import DATA, REPO
from zoo.cli.export import export
from zoo.models.module import DescriptorModule
from zoo.registry import BACKBONES, HEADS

MODELS = [*((b, h) for b in BACKBONES.names() for h in HEADS.names() if h != "towers" or b == "towers"),
          ("towers", "towers-hinge")]  # a head per tower, each a hinge head


@pytest.mark.parametrize("backbone,head", MODELS)
@pytest.mark.parametrize("fmt", ["torchscript", "onnx"])
def test_exported_equals_eager(backbone, head, fmt, tmp_path):
    if fmt == "onnx":
        pytest.importorskip("onnxscript", reason="ONNX export needs the extra: pip install '.[export]'")
        pytest.importorskip("onnxruntime", reason="checking ONNX needs the extra: pip install '.[export]'")
    torch.manual_seed(0)
    scales = [1.0, 1.5] if backbone == "towers" else [1.0]  # towers: one per scale, two or more
    data = {**DATA, "patch": {**DATA["patch"], "scales": scales}}
    config = {"name": "towers", "head": {"name": "hinge"}} if head == "towers-hinge" else {"name": head}
    module = DescriptorModule({"name": backbone}, config, 2 * len(scales), data=data)
    errors = export(module, fmt, tmp_path)
    assert set(errors) == ({"embedder"} if head == "hinge" else {"embedder", "scorer"})  # a distance needs none
    assert all(e <= 1e-4 for e in errors.values()), errors
    card = json.loads((tmp_path / "descriptor.json").read_text())
    assert card["patch"] == data["patch"] and card["descriptor_size"] == module.descriptor_size
    assert card["score"].startswith("sum over 2 towers of the") == head.startswith("towers")


def test_a_patch_of_two_scales_exports_with_four_input_channels(tmp_path):
    torch.manual_seed(0)
    data = {**DATA, "patch": {**DATA["patch"], "scales": [1.0, 1.5]}}
    module = DescriptorModule({"name": "resnet8"}, {"name": "metric"}, 4, data=data)
    errors = export(module, "torchscript", tmp_path)
    assert all(e <= 1e-4 for e in errors.values()), errors
    card = json.loads((tmp_path / "descriptor.json").read_text())
    assert card["in_channels"] == 4 and card["patch"]["scales"] == [1.0, 1.5]
    assert torch.jit.load(tmp_path / "embedder.pt")(torch.zeros(3, 4, 64, 64)).shape == (3, module.descriptor_size)


@pytest.mark.slow
def test_export_cli_and_a_bad_format(tmp_path):
    torch.manual_seed(0)
    module = DescriptorModule({"name": "resnet8"}, {"name": "metric"}, data=DATA)
    ckpt = tmp_path / "model.ckpt"
    torch.save({"hyper_parameters": dict(module.hparams), "state_dict": module.state_dict()}, ckpt)
    res = subprocess.run([sys.executable, "-m", "zoo.export", f"ckpt={ckpt}", "format=torchscript",
                          f"out={tmp_path / 'ts'}", f"hydra.run.dir={tmp_path / 'run'}"], cwd=REPO,
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    scripted = torch.jit.load(str(tmp_path / "ts" / "embedder.pt"))
    x = torch.rand(3, 2, 64, 64)
    with torch.no_grad():
        np.testing.assert_allclose(scripted(x).numpy(), module.eval().embed(x).numpy(), atol=1e-4)
    assert json.loads((tmp_path / "run" / "metrics.json").read_text())["max_abs_diff/scorer"] <= 1e-4
    res = subprocess.run([sys.executable, "-m", "zoo.export", f"ckpt={ckpt}", "format=tflite",
                          f"hydra.run.dir={tmp_path / 'run2'}"], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert res.returncode == 2 and "format='tflite': choose from torchscript, onnx" in res.stderr
    assert "Traceback" not in res.stderr
