"""Patch extraction throughput on one HDL-64E scan with ~10k keypoints, over cube sizes; the exact
(point-wise) extractor and the 0.4 m cube are the baselines measured in the same run."""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from datamodules.keypoints import uniform_sample
from datamodules.patches import PatchExtractor, PatchParams
from datamodules.scans.io import read_frame
from datamodules.scans.synthetic.sequence import SyntheticSequence


def _scan(cfg: DictConfig) -> tuple[np.ndarray, np.ndarray, str]:
    if cfg.scan and Path(cfg.scan).is_file():
        points, intensity = read_frame(Path(cfg.scan))
        return points, intensity, f"real `{Path(cfg.scan).name}`"
    scan = SyntheticSequence("hdl64e", seed=0, frames=1)[0]
    return scan.points, scan.intensity, "simulated HDL-64E frame"


def _time(points, intensity, keys, params: PatchParams, repeats: int) -> float:
    """Median seconds for the whole extraction (per-scan aggregation + all patches)."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        PatchExtractor(points, intensity, params).patches(keys)
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def run(cfg: DictConfig, data: DictConfig) -> tuple[dict[str, float], str]:
    points, intensity, what = _scan(cfg)
    keys = points[uniform_sample(points, cfg.keypoint_radius)]
    rng = np.random.default_rng(0)
    keys = keys[rng.choice(len(keys), min(cfg.keypoints, len(keys)), replace=False)]
    PatchExtractor(points[:2000], intensity[:2000], PatchParams(grid_factor=0)).patches(keys[:10])  # JIT warm-up
    metrics, rows = {}, []
    for cube in cfg.cubes:
        exact = _time(points, intensity, keys, PatchParams(cube_size=cube, grid_factor=0), cfg.repeats)
        grid = {f: _time(points, intensity, keys, PatchParams(cube_size=cube, grid_factor=f), cfg.repeats)
                for f in cfg.grid_factors}
        for f, t in grid.items():
            metrics[f"patches/f{f}/cube{cube}/patches_per_s"] = len(keys) / t
            metrics[f"patches/f{f}/cube{cube}/ms_per_patch"] = 1e3 * t / len(keys)
        metrics[f"patches/exact/cube{cube}/patches_per_s"] = len(keys) / exact
        rows.append((cube, exact, grid))
    first = rows[0][2]
    lines = ["| cube (m) | exact: patches/s | " + " | ".join(f"grid x{f}: patches/s | ms/patch | vs {rows[0][0]} m"
                                                           for f in cfg.grid_factors) + " |",
             "|---|---|" + "---|---|---|" * len(cfg.grid_factors)]
    for cube, exact, grid in rows:
        cells = " | ".join(f"{len(keys) / t:,.0f} | {1e3 * t / len(keys):.4f} | {t / first[f]:.2f}x"
                           for f, t in grid.items())
        lines.append(f"| {cube} | {len(keys) / exact:,.0f} | {cells} |")
    for f in cfg.grid_factors:
        metrics[f"patches/f{f}/ratio_largest_to_smallest"] = rows[-1][2][f] / first[f]
    report = (f"## Patch extraction ({what}, {len(points):,} points, {len(keys):,} keypoints, "
              f"median of {cfg.repeats})\n\nTimes include the per-scan pre-aggregation. `exact` bins every "
              "point (the baseline); `grid xf` pre-aggregates cells f times finer than the patch voxels.\n\n"
              + "\n".join(lines) + "\n")
    return metrics, report
