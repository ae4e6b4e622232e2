"""`python -m zoo.export ckpt=RUN format=torchscript|onnx out=DIR`: a trained descriptor for C++ and
other runtimes.

Writes `embedder.pt|onnx` (decoded patches (B, C, R, R) float32 -> descriptors (B, D)), for a head
whose score is not minus the Euclidean distance also `scorer.pt|onnx` (two descriptor batches (B, D) ->
scores (B,), e.g. the metric head's logit difference), both
with a dynamic batch size, and `descriptor.json`: the patch definition, channels, keypoint sampling and
patch encoding a caller must reproduce. Each exported graph is run against the eager model on random
input (ONNX through onnxruntime, where installed) and the largest difference is reported.
"""
from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import hydra
import numpy as np
import torch
from omegaconf import DictConfig
from torch import nn

from datamodules.configs import CONFIG_DIR
from datamodules.errors import DataError
from datamodules.patches import EMPTY, PatchParams
from zoo.cli.app import clean_errors, write_outputs
from zoo.descriptors.inference import Embedder
from zoo.descriptors.onnx import export_onnx, session
from zoo.models.checkpoints import load_module, resolve_checkpoint
from zoo.models.module import DescriptorModule

FORMATS = ("torchscript", "onnx")


class Scorer(nn.Module):
    """Two descriptor batches (B, D) -> scores (B,) of aligned rows (higher = more alike)."""

    def __init__(self, module: DescriptorModule):
        super().__init__()
        self.head = module.head

    def forward(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        return self.head.score(a, b)


def graphs(module: DescriptorModule) -> dict[str, tuple[nn.Module, tuple[torch.Tensor, ...]]]:
    """The graphs to export with example inputs: the embedder, and the scorer of a head whose score is not
    a plain distance (metric, a head per tower)."""
    module = module.float().eval().to(memory_format=torch.contiguous_format)
    c, d = module.hparams.in_channels, module.descriptor_size
    size = module.backbone.patch_size
    out = {"embedder": (Embedder(module).eval(), (torch.rand(4, c, size, size),))}
    if not module.head.distance_score:
        out["scorer"] = (Scorer(module).eval(), (torch.randn(4, d), torch.randn(4, d)))
    return out


def export_graph(graph: nn.Module, example: tuple[torch.Tensor, ...], path: Path, fmt: str) -> None:
    """One graph as TorchScript (traced) or ONNX (torch.export-based exporter), batch dimension dynamic."""
    if fmt == "torchscript":
        torch.jit.trace(graph, example).save(str(path))
        return
    export_onnx(graph, example, path)


def run_exported(path: Path, fmt: str, inputs: tuple[torch.Tensor, ...]) -> np.ndarray | None:
    """Outputs of an exported graph; None for ONNX where onnxruntime is not installed."""
    if fmt == "torchscript":
        return torch.jit.load(str(path))(*inputs).detach().numpy()
    try:
        ort = session(path, threads=torch.get_num_threads())
    except DataError:  # no onnxruntime
        return None
    names = [i.name for i in ort.get_inputs()]
    return ort.run(None, {n: x.numpy() for n, x in zip(names, inputs)})[0]


def export(module: DescriptorModule, fmt: str, out: Path, check_batch: int = 7) -> dict[str, float]:
    """Export `module` into `out`; returns the largest |exported - eager| per graph (NaN: not checked)."""
    if fmt not in FORMATS:
        raise DataError(f"format={fmt!r}: choose from {', '.join(FORMATS)}")
    out.mkdir(parents=True, exist_ok=True)
    suffix = {"torchscript": "pt", "onnx": "onnx"}[fmt]
    errors = {}
    for name, (graph, example) in graphs(module).items():
        path = out / f"{name}.{suffix}"
        export_graph(graph, example, path, fmt)
        check = tuple(torch.rand(check_batch, *x.shape[1:]) * 2 - 1 for x in example)  # another batch size
        got = run_exported(path, fmt, check)
        with torch.no_grad():
            errors[name] = float("nan") if got is None else float(np.abs(got - graph(*check).numpy()).max())
    data = module.hparams.data or {}
    card = {"model": module.name, "descriptor_size": module.descriptor_size, "in_channels": module.hparams.in_channels,
            "score": module.head.score_text,
            "patch": asdict(PatchParams(**data["patch"])) if "patch" in data else None,  # with its scales
            "channels": data.get("channels"), "keypoints": data.get("keypoints"),
            "sensor": data.get("sensor"), "extraction_version": data.get("extraction_version"),
            "encoding": {"empty_voxel": EMPTY, "depth": "mean offset along the patch frame's depth axis (view: the "
                         "horizontal bearing to the keypoint; sensor: x), [-cube/2, cube/2] -> [0, 1]",
                         "intensity": "mean intensity in [0, 1]", "rows": "row 0 = top of the cube",
                         "columns": "column 0 = the viewer's left (right = depth x up)",
                         "layout": "for each of patch.scales in order (a cube of edge cube_size x scale), the "
                                   "channels in order"}}
    (out / "descriptor.json").write_text(json.dumps(card, indent=2) + "\n")
    return errors


@hydra.main(config_path=str(CONFIG_DIR), config_name="export", version_base="1.3")
@clean_errors
def main(cfg: DictConfig) -> None:
    path = resolve_checkpoint(cfg.ckpt)
    module = load_module(path)
    out = Path(cfg.out or cfg.paths.output_dir)
    errors = export(module, cfg.format, out)
    metrics = {f"max_abs_diff/{name}": e for name, e in errors.items()}
    rows = "\n".join(f"| {name} | `{name}.{'pt' if cfg.format == 'torchscript' else 'onnx'}` | "
                     f"{'not checked (pip install onnxruntime)' if np.isnan(e) else f'{e:.2e}'} |"
                     for name, e in errors.items())
    report = (f"# Export of {module.name} ({path}) as {cfg.format}\n\nwritten to `{out}`\n\n"
              f"| graph | file | max abs difference to eager (fp32, batch 7) |\n|---|---|---|\n{rows}\n\n"
              "`descriptor.json`: patch definition, channels, keypoint sampling and patch encoding.\n")
    write_outputs(cfg.paths.output_dir, metrics, report)


if __name__ == "__main__":
    main()
