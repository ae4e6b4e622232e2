"""Model sizes and speed: parameters, training pairs/s (with and without in-batch mining) and descriptor
patches/s per backbone x head, relative to the paper's DenseNet + metric measured in the same run;
descriptors/s both of the eager module and of the inference graph `LearnedDescriptor` runs
(`zoo.inference`), as a ratio."""
from __future__ import annotations

import time
import warnings

import torch
from omegaconf import DictConfig

from zoo.benchmarks.inference import embed_all, patches_per_s
from zoo.learned import LearnedDescriptor
from zoo.mining import MiningParams
from zoo.module import DescriptorModule


def _train_rate(module: DescriptorModule, batch: int, steps: int, bf16: bool) -> float:
    """Training pairs/s of `module.training_step` (with its in-batch mining) on random patches, each item at
    its own place: the positive pair on one track, the negative pair on two others."""
    opt = torch.optim.Adam(module.parameters(), 1e-4)
    a, b = (torch.rand(batch, 2, module.hparams.in_channels, 64, 64) for _ in range(2))
    y = torch.tensor([[1, 0]] * batch)
    track = torch.arange(3 * batch).view(batch, 3)
    place_a, place_b = (torch.zeros(batch, 2, 5, dtype=torch.long) for _ in range(2))
    place_a[..., 1], place_b[..., 1] = track[:, :2], track[:, [0, 2]]
    place_a[..., 0], place_b[..., 0] = place_a[..., 1], place_b[..., 1]  # every track its own sequence
    module.train()

    def step():
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            loss = module.training_step((a, b, y, place_a, place_b), 0)
        loss.backward()
        opt.step()
        opt.zero_grad()

    with warnings.catch_warnings():  # self.log outside a trainer
        warnings.simplefilter("ignore")
        step()
        start = time.perf_counter()
        for _ in range(steps):
            step()
    return 2 * batch * steps / (time.perf_counter() - start)


def _embed_rate(module: DescriptorModule, batch: int, bf16: bool, repeats: int = 3) -> float:
    x = torch.rand(batch, module.hparams.in_channels, 64, 64)
    module.eval()
    return patches_per_s(lambda: embed_all(module.embed, x, batch, autocast=bf16), batch, repeats)


def _graph_rate(module: DescriptorModule, batch: int, bf16: bool, repeats: int = 3) -> float:
    """Descriptors/s of the inference graph in the eager figure's precision, at its own batch size."""
    d = LearnedDescriptor(module, module.name, precision="bf16" if bf16 else "fp32")
    x = torch.rand(batch, module.hparams.in_channels, 64, 64)
    return patches_per_s(lambda: embed_all(d.graph, x, d.batch, d.dtype), batch, repeats)


def run(cfg: DictConfig, data: DictConfig) -> tuple[dict[str, float], str]:
    bf16 = bool(cfg.bf16) and torch.cpu._is_avx512_bf16_supported()
    metrics, rows = {}, []
    for backbone in cfg.backbones:
        for head in cfg.heads:
            module = DescriptorModule({"name": backbone}, {"name": head})
            name = module.name
            params = sum(p.numel() for p in module.parameters())
            bb_params = sum(p.numel() for p in module.backbone.parameters())
            rate = _train_rate(module, cfg.batch_size, cfg.steps, bf16)
            module.mining = MiningParams(weight=0.0)
            plain = _train_rate(module, cfg.batch_size, cfg.steps, bf16)
            embed = _embed_rate(module, cfg.embed_batch, bf16)
            graph = _graph_rate(module, cfg.embed_batch, bf16)
            metrics |= {f"models/{name}/params": params, f"models/{name}/backbone_params": bb_params,
                        f"models/{name}/train_pairs_per_s": rate, f"models/{name}/train_pairs_per_s_no_mining": plain,
                        f"models/{name}/embed_patches_per_s": embed,
                        f"models/{name}/graph_patches_per_s": graph,
                        f"models/{name}/descriptor_size": module.descriptor_size}
            rows.append((name, bb_params, params, module.descriptor_size, rate, plain, embed, graph))
    base = rows[0]
    lines = ["| model | backbone params | total params | descriptor | train pairs/s | vs first | without mining | "
             "descriptors/s, eager | vs first | descriptors/s, inference graph | vs eager |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    lines += [f"| {n} | {bp:,} | {p:,} | {d} | {r:.0f} | {r / base[4]:.2f}x | {q / r:.2f}x faster | {e:.0f} | "
              f"{e / base[6]:.2f}x | {g:.0f} | {g / e:.2f}x |" for n, bp, p, d, r, q, e, g in rows]
    precision = "bf16 autocast" if bf16 else "float32"
    return metrics, (f"## Models (CPU, {precision}, training batch {cfg.batch_size} items = "
                     f"{2 * cfg.batch_size} pairs)\n\n" + "\n".join(lines) + "\n")
