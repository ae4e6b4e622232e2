"""Simulated against real scans, side by side: range histogram, points per ring, intensity histogram,
points per keypoint cube and the share of empty voxels in training patches, for each simulator variant
(`realism.variants`: overrides of `data.source`) and a real recording of the same sensor.

Each statistic's agreement with the real one is the overlap of the two normalised histograms (1 = the
same distribution; for points per ring, of the shares of points per ring). Rings of real points are the nearest laser elevation of the sensor model.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from datamodules.keypoints import KeypointParams, select_keypoints
from datamodules.patches import PatchExtractor, PatchParams
from datamodules.scans.folder import FolderSequence
from datamodules.scans.scan import Scan
from datamodules.scans.sensor import load_sensor
from zoo.plots import realism_figure

BINS = {"range_m": np.linspace(0.0, 80.0, 41), "intensity": np.linspace(0.0, 1.0, 21),
        "cube_points": np.geomspace(100, 20000, 25), "empty_share": np.linspace(0.5, 1.0, 26)}


def statistics(scans: list[Scan], elevations_deg: np.ndarray, patch: PatchParams, keys: KeypointParams
               ) -> dict[str, np.ndarray]:
    """Per-statistic samples over `scans` (points per ring: the mean per frame of each laser)."""
    out = {name: [] for name in (*BINS, "ring_points")}
    for scan in scans:
        points = scan.points.astype(np.float64)
        r = np.linalg.norm(points, axis=1)
        elevation = np.rad2deg(np.arcsin(points[:, 2] / np.maximum(r, 1e-9)))
        ring = np.abs(elevation[:, None] - elevations_deg[None, :]).argmin(1)
        extractor = PatchExtractor(scan.points, scan.intensity, patch)
        chosen = select_keypoints(scan.points, extractor, keys)
        codes, counts = extractor.patches(scan.points[chosen].astype(np.float64))
        out["range_m"].append(r)
        out["intensity"].append(scan.intensity)
        out["ring_points"].append(np.bincount(ring, minlength=len(elevations_deg)))
        out["cube_points"].append(counts)
        out["empty_share"].append((codes[:, 0] == 0).mean((1, 2)))
    stats = {name: np.concatenate(v) for name, v in out.items() if name != "ring_points"}
    stats["ring_points"] = np.mean(out["ring_points"], axis=0)
    return stats


def shares(samples: np.ndarray, bins: np.ndarray) -> np.ndarray:
    """Normalised histogram of `samples` over `bins` (values beyond the edges in the end bins)."""
    counts = np.histogram(np.clip(samples, bins[0], bins[-1]), bins)[0]
    return counts / max(counts.sum(), 1)


def run(cfg: DictConfig, data: DictConfig) -> tuple[dict[str, float], str]:
    real_root = Path(cfg.real_root)
    if not real_root.is_dir():
        return {}, f"## Simulated vs real scans\n\nskipped: no real recording at `{real_root}`\n"
    sensor = load_sensor(cfg.sensor)
    elevations = np.asarray(sensor.elevations_deg, np.float64)
    patch, keys = PatchParams(**data.patch), KeypointParams(**data.keypoints)
    real_seq = FolderSequence(real_root, sensor=cfg.sensor)
    real = statistics([real_seq.load(i, np.eye(4)) for i in range(min(cfg.frames, len(real_seq)))],
                      elevations, patch, keys)
    variants = {}
    for name, overrides in cfg.variants.items():
        source = OmegaConf.merge(OmegaConf.to_container(data.source, resolve=True), overrides)
        seq = instantiate(source)(seed=cfg.seed, frames=cfg.frames)
        variants[name] = statistics(list(seq), elevations, patch, keys)
    real_name = f"real {real_root.name}"
    histograms = {name: {stat: shares(s[stat], bins) for stat, bins in BINS.items()}
                  | {"ring_points": s["ring_points"] / s["ring_points"].sum()}
                  for name, s in {**variants, real_name: real}.items()}
    metrics, rows = {}, []
    for name, sim in variants.items():
        cells = []
        for stat in BINS:
            value = float(np.minimum(histograms[name][stat], histograms[real_name][stat]).sum())
            metrics[f"realism/{name}/{stat}_overlap"] = value
            cells.append(f"{np.median(sim[stat]):.3g} ({value:.2f})")
        ring = float(np.minimum(histograms[name]["ring_points"], histograms[real_name]["ring_points"]).sum())
        metrics |= {f"realism/{name}/ring_overlap": ring, f"realism/{name}/points": float(sim["ring_points"].sum())}
        rows.append(f"| {name} | {sim['ring_points'].sum():,.0f} ({ring:.2f}) | " + " | ".join(cells) + " |")
    rows.append(f"| real `{real_root.name}` | {real['ring_points'].sum():,.0f} | "
                + " | ".join(f"{np.median(real[stat]):.3g}" for stat in BINS) + " |")
    out = Path(cfg.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    realism_figure(histograms, BINS).savefig(out / "realism.png", dpi=90)
    report = (f"## Simulated vs real scans ({cfg.sensor}, {cfg.frames} frames each, simulator seed {cfg.seed})\n\n"
              "Median of each statistic, and in brackets the overlap of its histogram with the real one "
              "(1 = the same distribution; points per frame: overlap of the share of points per ring). "
              f"Patches at the training keypoints (sampling {keys.radius} m, cube {patch.cube_size} m).\n\n"
              "| scans | points per frame (rings) | range (m) | intensity | points per cube | empty voxels |\n"
              "|---|---|---|---|---|---|\n" + "\n".join(rows) + "\n\n![realism](realism.png)\n")
    return metrics, report
