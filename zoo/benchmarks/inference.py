"""Fast CPU inference, lever by lever: descriptors/s of each backbone x head from the eager module (the
baseline, same run) through the inference graph of `zoo.descriptors.inference`, FLOPs per patch against this CPU's
measured matmul peak, and, for a trained checkpoint, FPR95 on the fixed test pairs of the inference path
against the fp32 eager model."""
from __future__ import annotations

import time
from collections.abc import Callable
from contextlib import nullcontext
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig
from torch.utils.flop_counter import FlopCounterMode

from datamodules.patches import decode
from zoo.descriptors.learned import LearnedDescriptor
from zoo.evaluation.data import check_patch, evaluation_data
from zoo.models.checkpoints import default_data_info
from zoo.models.metrics import fpr_at_tpr
from zoo.models.module import DescriptorModule

Embed = Callable[[torch.Tensor], torch.Tensor]


def embed_all(fn: Embed, x: torch.Tensor, batch: int, dtype: torch.dtype = torch.float32,
              autocast: bool = False) -> torch.Tensor:
    """fn over `x` in batches, inputs cast to `dtype` and channels_last; float32 output."""
    context = torch.autocast("cpu", dtype=torch.bfloat16) if autocast else nullcontext()
    with torch.no_grad(), context:
        return torch.cat([fn(x[i:i + batch].to(dtype).contiguous(memory_format=torch.channels_last)).float()
                          for i in range(0, len(x), batch)])


def patches_per_s(run: Callable[[], object], n: int, repeats: int) -> float:
    """n / best seconds of `repeats` calls after one warm-up call."""
    run()
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - start)
    return n / best


def matmul_peak(dtype: torch.dtype, size: int = 2048, repeats: int = 5) -> float:
    """FLOP/s of a large square matmul: this CPU's practical peak in `dtype`."""
    a, b = torch.randn(size, size, dtype=dtype), torch.randn(size, size, dtype=dtype)
    return patches_per_s(lambda: a @ b, 2 * size ** 3, repeats)


def flops_per_patch(module: DescriptorModule) -> int:
    """FLOPs of embedding one patch (convolutions and linear layers, as torch's FLOP counter counts)."""
    x = torch.zeros(1, module.hparams.in_channels, 64, 64)
    with torch.no_grad(), FlopCounterMode(display=False) as counter:
        module.eval().embed(x)
    return counter.get_total_flops()


def levers(module: DescriptorModule, x: torch.Tensor, cfg: DictConfig, bf16: bool) -> list[tuple[str, float]]:
    """(step, patches/s), each step adding one lever to the one before; bf16 steps where `bf16`."""
    precision = "bf16" if bf16 else "fp32"
    fp32, low = (LearnedDescriptor(module, "", precision=p).graph for p in ("fp32", precision))
    dtype = torch.bfloat16 if bf16 else torch.float32
    steps: list[tuple[str, Callable[[], object]]] = [
        ("eager module, fp32, batches of 1024 (baseline)", lambda: embed_all(module.embed, x, 1024))]
    if bf16:
        steps.append(("+ bf16 autocast (the path before `zoo.descriptors.inference`)",
                      lambda: embed_all(module.embed, x, 1024, autocast=True)))
    steps.append(("+ BatchNorm folded, channels_last weights", lambda: embed_all(fp32, x, 1024, autocast=bf16)))
    if bf16:
        steps.append(("+ bf16 weights instead of autocast", lambda: embed_all(low, x, 1024, dtype)))
    steps.append((f"+ batches of {cfg.batch}", lambda: embed_all(low, x, cfg.batch, dtype)))
    if cfg.compile:
        compiled = LearnedDescriptor(module, "", compile=True, batch=cfg.batch).graph
        steps.append(("+ torch.compile (Inductor, frozen weights)", lambda: embed_all(compiled, x, cfg.batch, dtype)))
    return [(name, patches_per_s(run, len(x), cfg.repeats)) for name, run in steps]


def fidelity(ckpt: str, data: DictConfig, cfg: DictConfig) -> dict[str, float]:
    """FPR95 on the fixed test pairs of `data`: fp32 eager embeddings against the inference path's
    (default precision, and compiled where `cfg.compile`), all scored by the head in fp32."""
    d = LearnedDescriptor.from_checkpoint(ckpt)
    dm = evaluation_data(data)
    check_patch(d, dm, Path(ckpt), cached=True)
    dm.prepare_data()
    arrays = dm.pair_arrays("test")
    pairs, labels = np.array(arrays["pairs"]), torch.from_numpy(np.array(arrays["labels"]))
    unique, inverse = np.unique(pairs, return_inverse=True)
    inverse = inverse.reshape(pairs.shape)
    codes = dm.store("test", d.channels).codes(unique)
    paths = {"eager fp32": lambda: torch.cat([embed_all(d.module.embed, torch.from_numpy(decode(c, d.channels)), 1024)
                                              for c in np.array_split(codes, max(1, len(codes) // 8192))]),
             f"inference graph, {d.precision}": lambda: torch.from_numpy(d.embed_codes(codes))}
    if cfg.compile:
        fast = LearnedDescriptor(d.module, d.identity, compile=True, batch=cfg.batch)
        paths[f"inference graph, {fast.precision}, compiled"] = lambda: torch.from_numpy(fast.embed_codes(codes))
    out = {}
    for name, embed in paths.items():
        e = embed()
        with torch.no_grad():
            out[name] = fpr_at_tpr(d.module.head.score(e[inverse[:, 0]], e[inverse[:, 1]]).double(), labels)
    return out | {"pairs": len(pairs)}


def run(cfg: DictConfig, data: DictConfig) -> tuple[dict[str, float], str]:
    torch.manual_seed(0)
    x = torch.rand(cfg.patches, 2, 64, 64)
    bf16 = torch.cpu._is_avx512_bf16_supported()  # without bfloat16 units a bf16 matmul is emulated, ~50x slower
    peaks = {"fp32": matmul_peak(torch.float32)} | ({"bf16": matmul_peak(torch.bfloat16)} if bf16 else {})
    metrics = {f"inference/peak_{k}_gflops": v / 1e9 for k, v in peaks.items()}
    precision = "bf16" if bf16 else "fp32"
    sections = []
    for backbone in cfg.backbones:
        for head in cfg.heads:
            module = DescriptorModule({"name": backbone}, {"name": head}, data=default_data_info()).eval()
            flops = flops_per_patch(module)
            rows = levers(module, x, cfg, bf16)
            base, (best_step, best) = rows[0][1], max(rows, key=lambda row: row[1])
            share = flops * best / peaks[precision]
            metrics |= {f"inference/{module.name}/flops_per_patch": flops,
                        f"inference/{module.name}/baseline_per_s": base,
                        f"inference/{module.name}/best_per_s": best, f"inference/{module.name}/speedup": best / base,
                        f"inference/{module.name}/share_of_peak": share}
            lines = [f"| {name} | {rate:,.0f} | {rate / rows[max(i - 1, 0)][1]:.2f}x | {rate / base:.2f}x |"
                     for i, (name, rate) in enumerate(rows)]
            fastest = best_step.lstrip("+ ")
            sections.append(f"### {module.name}: {flops / 1e6:.1f} MFLOP per patch; fastest path ({fastest}) "
                            f"{flops * best / 1e9:.0f} GFLOP/s = {100 * share:.0f} % of the {precision} matmul peak\n\n"
                            "| step | descriptors/s | vs step before | vs baseline |\n|---|---|---|---|\n"
                            + "\n".join(lines) + "\n")
    if cfg.ckpt:
        fprs = fidelity(cfg.ckpt, data, cfg)
        pairs = fprs.pop("pairs")
        reference = fprs["eager fp32"]
        metrics |= {f"inference/fpr95/{name}": v for name, v in fprs.items()}
        sections.append(f"### FPR95 of `{cfg.ckpt}` on {pairs:,} fixed test pairs, by embedding path\n\n"
                        "| path | FPR95 (%) | vs eager fp32 (points) |\n|---|---|---|\n"
                        + "\n".join(f"| {n} | {100 * v:.3f} | {100 * (v - reference):+.3f} |" for n, v in fprs.items())
                        + "\n")
    peak = ", ".join(f"{v / 1e9:.0f} GFLOP/s {k}" for k, v in peaks.items())
    report = (f"## Inference ({cfg.patches:,} random patches, {torch.get_num_threads()} threads; matmul peak "
              f"{peak}{'' if bf16 else '; no bfloat16 units'})\n\n"
              + "\n".join(sections))
    return metrics, report
