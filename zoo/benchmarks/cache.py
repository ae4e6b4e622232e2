"""The extraction cache at scale: bytes per patch dense and sparse (measured on the `data` config's
training split, its pair lists included), the cache size that gives for all 22 KITTI odometry sequences,
and training items/s the DataLoader serves from each storage against the training rate of the default
model (same run)."""
from __future__ import annotations

import time
from pathlib import Path

import torch
from hydra.utils import instantiate
from omegaconf import DictConfig, open_dict

from datamodules.datamodule import PatchPairDataModule
from zoo.benchmarks.models import _train_rate
from zoo.models.module import DescriptorModule

KITTI_FRAMES = 43_552  # KITTI odometry sequences 00-21 (00-10: 23,201 with poses; 11-21: 20,351)


def _data(data: DictConfig, storage: str) -> PatchPairDataModule:
    cfg = data.copy()
    with open_dict(cfg):
        cfg.storage = storage
    dm = instantiate(cfg)
    dm.prepare_data()
    dm.setup()
    return dm


def _bytes(dm: PatchPairDataModule, split: str = "train") -> int:
    """Bytes of a split in the cache: its parts and its pair lists."""
    return sum(p.stat().st_size for p in (dm.cache_dir / split).rglob("*.npy"))


def _items_per_s(dm: PatchPairDataModule, batches: int) -> float:
    """Training items per second from the shuffled DataLoader (in_batch: a positive pair each; sampled: a
    positive and a negative pair)."""
    loader = iter(dm.train_dataloader())
    next(loader)  # workers started
    start = time.perf_counter()
    items = sum(len(next(loader)[0]) for _ in range(batches))
    return items / (time.perf_counter() - start)


def run(cfg: DictConfig, data: DictConfig) -> tuple[dict[str, float], str]:
    stores = {storage: _data(data, storage) for storage in ("dense", "sparse")}
    dense = stores["dense"]
    frames = sum(len(seq) for seq in dense.build("train"))
    patches = dense.stats["train"]["patches"]
    per_patch = {s: _bytes(dm) / patches for s, dm in stores.items()}
    rates = {s: _items_per_s(dm, cfg.batches) for s, dm in stores.items()}
    module = DescriptorModule({"name": "densenet"}, {"name": "metric"})
    bf16 = torch.cpu._is_avx512_bf16_supported()
    training = _train_rate(module, data.batch_size, cfg.train_steps, bf16) / 2  # pairs/s -> items/s
    metrics = {f"cache/{s}/bytes_per_patch": b for s, b in per_patch.items()}
    metrics |= {f"cache/{s}/kitti_gb": KITTI_FRAMES * patches / frames * b / 1e9 for s, b in per_patch.items()}
    metrics |= {f"cache/{s}/loader_items_per_s": r for s, r in rates.items()}
    metrics |= {"cache/patches_per_frame": patches / frames, "cache/training_items_per_s": training}
    rows = "\n".join(f"| {s} | {per_patch[s]:,.0f} | {per_patch['dense'] / per_patch[s]:.1f}x | "
                     f"{metrics[f'cache/{s}/kitti_gb']:,.0f} | {rates[s]:,.0f} | {rates[s] / training:.1f}x |"
                     for s in ("dense", "sparse"))
    report = (f"## Cache at scale ({dense.name}: {patches:,} training patches from {frames} frames = "
              f"{patches / frames:.0f} per frame; DataLoader with {data.num_workers} workers, batch {data.batch_size})"
              "\n\n| storage | bytes per patch (with its track, frame, world and pairs) | smaller | "
              "full KITTI odometry (GB) | loader items/s | vs training |\n|---|---|---|---|---|---|\n"
              f"{rows}\n\nKITTI: {KITTI_FRAMES:,} frames at this config's patches and pairs per frame. Training: "
              f"DenseNet + metric, {training:,.0f} items/s (bf16 where available), measured in this run. "
              f"Cache: `{Path(dense.cache_root)}`.\n")
    return metrics, report
