"""Fast CPU inference, lever by lever: descriptors/s of each backbone x head from the eager module (the
baseline, same run) through the inference graph and this machine's plan (`zoo.descriptors.inference`:
batch size, single-threaded workers, torch.compile) and ONNX Runtime (fp32, and int8 by its static
quantization), on uint8 patches decoded per batch as `describe` decodes them; FLOPs per patch against this
CPU's matmul peak measured in the same run; and, for a trained checkpoint, FPR95 on the fixed test pairs by
embedding path against the fp32 eager model."""
from __future__ import annotations

import tempfile
import time
from collections.abc import Callable
from contextlib import nullcontext
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf
from torch.utils.flop_counter import FlopCounterMode

from datamodules.patches import CHANNELS, decode
from zoo.descriptors.inference import inference_plan, onnx_installed
from zoo.descriptors.learned import LearnedDescriptor
from zoo.descriptors.onnx import OnnxGraph, export_onnx, session
from zoo.evaluation.data import check_patch, evaluation_data
from zoo.models.checkpoints import default_data_info
from zoo.models.metrics import fpr_at_tpr
from zoo.models.module import DescriptorModule

Embed = Callable[[torch.Tensor], torch.Tensor]


def random_codes(n: int, channels: int, seed: int = 0) -> np.ndarray:
    """uint8 patches (n, channels, 64, 64), 70 % of their voxels empty, like real patches."""
    rng = np.random.default_rng(seed)
    codes = rng.integers(1, 256, (n, channels, 64, 64), dtype=np.uint8)
    codes[rng.random(codes.shape) < 0.7] = 0
    return codes


def embed_all(fn: Embed, codes: np.ndarray, batch: int, dtype: torch.dtype = torch.float32,
              autocast: bool = False, channels: tuple[str, ...] = CHANNELS) -> torch.Tensor:
    """fn over uint8 `codes` in batches, each decoded, cast to `dtype` and channels_last; float32 output."""
    context = torch.autocast("cpu", dtype=torch.bfloat16) if autocast else nullcontext()
    with torch.no_grad(), context:
        return torch.cat([fn(torch.from_numpy(decode(codes[i:i + batch], channels)).to(dtype)
                             .contiguous(memory_format=torch.channels_last)).float()
                          for i in range(0, len(codes), batch)])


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
    x = torch.zeros(1, module.hparams.in_channels, 64, 64, device=next(module.parameters()).device)
    with torch.no_grad(), FlopCounterMode(display=False) as counter:
        module.eval().embed(x)
    return counter.get_total_flops()


def int8_embed(module: DescriptorModule, codes: np.ndarray, batch: int, workers: int) -> Callable[[], np.ndarray]:
    """ONNX Runtime's static int8 quantization of the embedding (QOperator, per-channel weights, calibrated on
    the first 1024 of `codes`), run as `backend='onnxruntime'` runs: a call embedding all `codes`."""
    from onnxruntime.quantization import CalibrationDataReader, QuantFormat, QuantType, quantize_static
    from onnxruntime.quantization.shape_inference import quant_pre_process

    class Patches(CalibrationDataReader):
        def __init__(self):
            self.batches = iter({"x": decode(codes[i:i + 64])} for i in range(0, min(len(codes), 1024), 64))

        def get_next(self) -> dict | None:
            return next(self.batches, None)

    d = LearnedDescriptor(module, "", precision="fp32", batch=batch, workers=workers, backend="torch")
    graph = d.graph.to(memory_format=torch.contiguous_format)  # exported, then replaced by the int8 session
    with tempfile.TemporaryDirectory() as tmp:
        fp32, ready, int8 = (Path(tmp) / f"{name}.onnx" for name in ("fp32", "ready", "int8"))
        export_onnx(graph, (torch.zeros(batch, *codes.shape[1:]),), fp32)
        quant_pre_process(str(fp32), str(ready))  # shapes inferred, graph optimised: as the quantizer asks
        quantize_static(str(ready), str(int8), Patches(), quant_format=QuantFormat.QOperator, per_channel=True,
                        activation_type=QuantType.QUInt8, weight_type=QuantType.QInt8)
        d.graph = OnnxGraph(session(int8, 1 if workers > 1 else torch.get_num_threads()))
    return lambda: d.embed_codes(codes)


def levers(module: DescriptorModule, codes: np.ndarray, cfg: DictConfig, bf16: bool
           ) -> list[tuple[str, float, float]]:
    """(step, patches/s, largest descriptor difference to the baseline's relative to its largest value); steps
    named '+ ...' add one lever to the step before, the others are alternatives to the torch path."""
    plan = inference_plan(torch.device("cpu"), batch=cfg.batch)
    threads, precision = cfg.workers or torch.get_num_threads(), plan.precision

    def described(**options) -> Callable[[], np.ndarray]:
        d = LearnedDescriptor(module, "", **({"backend": "torch"} | options))
        return lambda: d.embed_codes(codes)

    fp32 = LearnedDescriptor(module, "", precision="fp32", workers=1, backend="torch").graph
    steps: list[tuple[str, Callable[[], object]]] = [
        ("eager module, fp32, batches of 1024 (baseline)", lambda: embed_all(module.embed, codes, 1024))]
    if bf16:
        steps.append(("+ bf16 autocast (the path before `zoo.descriptors.inference`)",
                      lambda: embed_all(module.embed, codes, 1024, autocast=True)))
    steps.append(("+ BatchNorm folded, channels_last weights", lambda: embed_all(fp32, codes, 1024, autocast=bf16)))
    if bf16:
        steps.append(("+ bf16 weights instead of autocast", described(precision="bf16", batch=1024, workers=1)))
    steps.append((f"+ batches of {plan.batch}", described(precision=precision, batch=plan.batch, workers=1)))
    if threads > 1:
        steps.append((f"+ {threads} single-threaded workers",
                      described(precision=precision, batch=plan.batch, workers=threads)))
    if cfg.compile:
        steps.append(("+ torch.compile (Inductor, frozen weights)",
                      described(precision=precision, batch=plan.batch, workers=threads, compile=True)))
    if cfg.onnxruntime and onnx_installed():
        steps.append((f"ONNX Runtime fp32, batches of {plan.batch}, {threads} workers",
                      described(backend="onnxruntime", batch=plan.batch, workers=threads)))
        steps.append((f"ONNX Runtime int8 (static, per channel), batches of {plan.batch}, {threads} workers",
                      int8_embed(module, codes, plan.batch, threads)))
    reference = None
    rows = []
    for name, run in steps:
        out = torch.as_tensor(run()).float()
        reference = out if reference is None else reference
        error = float((out - reference).abs().max() / reference.abs().max().clamp_min(1e-12))
        rows.append((name, patches_per_s(run, len(codes), cfg.repeats), error))
    return rows


def fidelity(ckpt: str, data: DictConfig, cfg: DictConfig) -> dict[str, float]:
    """FPR95 on the fixed test pairs of `data`: fp32 eager embeddings against each inference path's (this
    machine's plan; one worker; ONNX Runtime; compiled where `cfg.compile`), all scored by the head in fp32."""
    d = LearnedDescriptor.from_checkpoint(ckpt)
    dm = evaluation_data(data)
    check_patch(d, dm, Path(ckpt), cached=True)
    dm.prepare_data()
    arrays = dm.pair_arrays("test")
    pairs, labels = np.array(arrays["pairs"]), torch.from_numpy(np.array(arrays["labels"]))
    unique, inverse = np.unique(pairs, return_inverse=True)
    inverse = inverse.reshape(pairs.shape)
    codes = dm.store("test", d.channels).codes(unique)
    plan = d.plan
    paths = {"eager fp32": lambda: embed_all(d.module.embed, codes, 1024, channels=d.channels),
             f"{plan.backend} {plan.precision}, batches of {plan.batch}, {plan.workers} workers (default)":
                 lambda: torch.from_numpy(d.embed_codes(codes))}
    options = {"precision": plan.precision, "batch": plan.batch, "backend": "torch"}
    if plan.workers > 1:
        one = LearnedDescriptor(d.module, d.identity, workers=1, **options)
        paths[f"torch {plan.precision}, one worker"] = lambda: torch.from_numpy(one.embed_codes(codes))
    if cfg.onnxruntime and onnx_installed():
        ort = LearnedDescriptor(d.module, d.identity, backend="onnxruntime", batch=plan.batch)
        paths["ONNX Runtime fp32"] = lambda: torch.from_numpy(ort.embed_codes(codes))
    if cfg.compile:
        fast = LearnedDescriptor(d.module, d.identity, compile=True, **options)
        paths[f"torch {plan.precision}, compiled"] = lambda: torch.from_numpy(fast.embed_codes(codes))
    out = {}
    for name, embed in paths.items():
        e = embed()
        with torch.no_grad():
            out[name] = fpr_at_tpr(d.module.head.score(e[inverse[:, 0]], e[inverse[:, 1]]).double(), labels)
    return out | {"pairs": len(pairs)}


def run(cfg: DictConfig, data: DictConfig) -> tuple[dict[str, float], str]:
    torch.manual_seed(0)
    bf16 = torch.cpu._is_avx512_bf16_supported()  # without bfloat16 units a bf16 matmul is emulated, ~50x slower
    peaks = {"fp32": matmul_peak(torch.float32)} | ({"bf16": matmul_peak(torch.bfloat16)} if bf16 else {})
    metrics = {f"inference/peak_{k}_gflops": v / 1e9 for k, v in peaks.items()}
    precision = "bf16" if bf16 else "fp32"
    sections = []
    for backbone in cfg.backbones:
        spec = {"name": backbone} if isinstance(backbone, str) else OmegaConf.to_container(backbone, resolve=True)
        options = ", ".join(f"{k}={v}" for k, v in spec.items() if k != "name")
        for head in cfg.heads:
            module = DescriptorModule(spec, {"name": head}, data=default_data_info()).eval()
            label = f"{module.name} ({options})" if options else module.name
            codes = random_codes(cfg.patches, module.hparams.in_channels)
            flops = flops_per_patch(module)
            rows = levers(module, codes, cfg, bf16)
            base = rows[0][1]
            torch_rows = [row for row in rows if not row[0].startswith("ONNX")]
            best_step, best, _ = max(torch_rows, key=lambda row: row[1])
            share = flops * best / peaks[precision]
            metrics |= {f"inference/{label}/flops_per_patch": flops,
                        f"inference/{label}/baseline_per_s": base,
                        f"inference/{label}/best_per_s": best, f"inference/{label}/speedup": best / base,
                        f"inference/{label}/share_of_peak": share}
            lines = []
            for i, (name, rate, error) in enumerate(rows):
                before = f"{rate / rows[i - 1][1]:.2f}x" if name.startswith("+") else "—"
                lines.append(f"| {name} | {rate:,.0f} | {before} | {rate / base:.2f}x | "
                             f"{100 * flops * rate / peaks[precision]:.0f} % | {error:.1e} |")
            fastest = best_step.lstrip("+ ")
            sections.append(f"### {label}: {flops / 1e6:.1f} MFLOP per patch; fastest torch path ({fastest}) "
                            f"{flops * best / 1e9:.0f} GFLOP/s = {100 * share:.0f} % of the {precision} matmul peak\n\n"
                            "| step | descriptors/s | vs step before | vs baseline | of the peak | max difference "
                            "(relative) |\n|---|---|---|---|---|---|\n" + "\n".join(lines) + "\n")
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
    report = (f"## Inference ({cfg.patches:,} patches, {torch.get_num_threads()} threads; matmul peak "
              f"{peak}{'' if bf16 else '; no bfloat16 units'})\n\n"
              + "\n".join(sections))
    return metrics, report
