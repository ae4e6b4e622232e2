"""Model sizes and speed: parameters, eager training pairs/s (hard negatives mined among the other side,
the default, among every patch, and none) and descriptor patches/s per backbone x head, relative to the
paper's DenseNet + metric measured in the same run; descriptors/s both of the eager module and of the
inference graph `LearnedDescriptor` runs (`zoo.descriptors.inference`), as a ratio. Training items are positive pairs
(`data.negatives=in_batch`), two pairs each with its shuffled negative."""
from __future__ import annotations

import time
import warnings

import torch
from omegaconf import DictConfig

from datamodules.batches import PositivePairs
from zoo.benchmarks.inference import embed_all, patches_per_s, random_codes
from zoo.descriptors.learned import LearnedDescriptor
from zoo.models.mining import MiningParams
from zoo.models.module import DescriptorModule


def _train_rate(module: DescriptorModule, batch: int, steps: int, bf16: bool) -> float:
    """Training pairs/s of `module.training_step` on random patches in the default's batches
    (`data.negatives=in_batch`): `batch` positive pairs, each on its own track and sequence, and as many
    shuffled negatives."""
    opt = torch.optim.Adam(module.parameters(), 1e-4)
    a, b = (torch.rand(batch, 1, module.hparams.in_channels, 64, 64) for _ in range(2))
    y = torch.ones(batch, 1, dtype=torch.long)
    places = torch.zeros(batch, 1, 5, dtype=torch.long)
    places[..., 0], places[..., 1] = torch.arange(batch)[:, None], torch.arange(batch)[:, None]
    module.train()

    def step():
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            loss = module.training_step(PositivePairs(a, b, y, places, places), 0)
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
    codes = random_codes(batch, module.hparams.in_channels)
    module.eval()
    return patches_per_s(lambda: embed_all(module.embed, codes, batch, autocast=bf16), batch, repeats)


def _graph_rate(module: DescriptorModule, batch: int, bf16: bool, repeats: int = 3) -> float:
    """Descriptors/s of `describe`'s network (this machine's plan) in the eager figure's precision."""
    d = LearnedDescriptor(module, module.name, precision="bf16" if bf16 else "fp32")
    codes = random_codes(batch, module.hparams.in_channels)
    return patches_per_s(lambda: d.embed_codes(codes), batch, repeats)


def run(cfg: DictConfig, data: DictConfig) -> tuple[dict[str, float], str]:
    bf16 = bool(cfg.bf16) and torch.cpu._is_avx512_bf16_supported()
    metrics, rows = {}, []
    for backbone in cfg.backbones:
        for head in cfg.heads:
            module = DescriptorModule({"name": backbone}, {"name": head})
            name = module.name
            params = sum(p.numel() for p in module.parameters())
            bb_params = sum(p.numel() for p in module.backbone.parameters())
            rate = _train_rate(module, cfg.batch_size, cfg.steps, bf16)  # mining's default: the other side
            module.mining = MiningParams(candidates="all")
            every = _train_rate(module, cfg.batch_size, cfg.steps, bf16)
            module.mining = MiningParams(weight=0.0)
            plain = _train_rate(module, cfg.batch_size, cfg.steps, bf16)
            embed = _embed_rate(module, cfg.embed_batch, bf16)
            graph = _graph_rate(module, cfg.embed_batch, bf16)
            metrics |= {f"models/{name}/params": params, f"models/{name}/backbone_params": bb_params,
                        f"models/{name}/train_pairs_per_s": rate, f"models/{name}/train_pairs_per_s_mining_all": every,
                        f"models/{name}/train_pairs_per_s_no_mining": plain,
                        f"models/{name}/embed_patches_per_s": embed,
                        f"models/{name}/graph_patches_per_s": graph,
                        f"models/{name}/descriptor_size": module.descriptor_size}
            rows.append((name, bb_params, params, module.descriptor_size, rate, every, plain, embed, graph))
    base = rows[0]
    lines = ["| model | backbone params | total params | descriptor | train pairs/s | vs first | mining among all | "
             "without mining | descriptors/s, eager | vs first | descriptors/s, inference graph | vs eager |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    lines += [f"| {n} | {bp:,} | {p:,} | {d} | {r:.0f} | {r / base[4]:.2f}x | {a / r:.2f}x | {q / r:.2f}x | {e:.0f} | "
              f"{e / base[7]:.2f}x | {g:.0f} | {g / e:.2f}x |" for n, bp, p, d, r, a, q, e, g in rows]
    precision = "bf16 autocast" if bf16 else "float32"
    return metrics, (f"## Models (CPU, {precision}, training batch {cfg.batch_size} positive pairs and as many "
                     "in-batch negatives; hard negatives among the other side, else as said, rates as ratios)"
                     "\n\n" + "\n".join(lines) + "\n")
