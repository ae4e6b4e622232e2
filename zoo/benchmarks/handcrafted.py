"""Handcrafted descriptor time per keypoint over neighbourhood radii (the paper's Table IV), on one
HDL-64E scan; FPFH at the smallest radius is the baseline of the ratios."""
from __future__ import annotations

import time

import numpy as np
from omegaconf import DictConfig

from datamodules.keypoints import uniform_sample
from zoo.benchmarks.patches import _scan
from zoo.descriptors.base import Descriptor


def run(cfg: DictConfig, data: DictConfig) -> tuple[dict[str, float], str]:
    points, intensity, what = _scan(cfg)
    keys = points[uniform_sample(points, cfg.keypoint_radius)]
    keys = keys[np.random.default_rng(0).choice(len(keys), min(cfg.keypoints, len(keys)), replace=False)]
    keys = keys.astype(np.float64)
    times = {}
    for name in cfg.methods:
        Descriptor.handcrafted(name, radius=0.5).describe((points[:3000], intensity[:3000]), keys[:4])  # JIT warm-up
        for radius in cfg.radii:
            d = Descriptor.handcrafted(name, radius=radius)
            start = time.perf_counter()
            d.describe((points, intensity), keys)
            times[name, radius] = (time.perf_counter() - start) / len(keys)
    base = times[cfg.methods[0], cfg.radii[0]]
    metrics = {f"handcrafted/{n}/r{r}/ms_per_keypoint": 1e3 * t for (n, r), t in times.items()}
    lines = ["| method | " + " | ".join(f"{r} m" for r in cfg.radii) + " |", "|---|" + "---|" * len(cfg.radii)]
    for name in cfg.methods:
        lines.append(f"| {name} | " + " | ".join(f"{1e3 * times[name, r]:.3f} ({times[name, r] / base:.1f}x)"
                                                for r in cfg.radii) + " |")
    return metrics, (f"## Handcrafted descriptors, ms per keypoint ({what}, {len(points):,} points, "
                     f"{len(keys)} keypoints; ratio to {cfg.methods[0]} at {cfg.radii[0]} m; "
                     "includes normals and neighbour search)\n\n" + "\n".join(lines) + "\n")
