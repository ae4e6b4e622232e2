"""Simulator throughput: whole sweeps per second against the bare Open3D ray cast of the same rays."""
from __future__ import annotations

import time

import numpy as np
import open3d as o3d
from hydra.utils import instantiate
from omegaconf import DictConfig


def run(cfg: DictConfig, data: DictConfig) -> tuple[dict[str, float], str]:
    seq = instantiate(data.source)(seed=cfg.seed, frames=cfg.frames)
    start = time.perf_counter()
    simulator = seq.simulator
    build = time.perf_counter() - start
    seq[0]  # warm-up
    start = time.perf_counter()
    counts = [len(seq[i]) for i in range(len(seq))]
    per_frame = (time.perf_counter() - start) / len(seq)

    sensor = seq.sensor_model
    rays = np.empty((sensor.lasers * sensor.columns, 6), np.float32)
    rays[:, :3] = seq.poses[0][:3, 3]
    rays[:, 3:] = sensor.directions().reshape(-1, 3) @ seq.poses[0][:3, :3].T
    rays = o3d.core.Tensor(rays)
    start = time.perf_counter()
    for _ in range(len(seq)):
        simulator.static_scene.cast_rays(rays)
    cast = (time.perf_counter() - start) / len(seq)
    metrics = {"simulator/frames_per_s": 1.0 / per_frame, "simulator/ms_per_frame": 1e3 * per_frame,
               "simulator/raycast_ms_per_frame": 1e3 * cast, "simulator/ratio_to_raycast": per_frame / cast,
               "simulator/scene_build_s": build, "simulator/points_mean": float(np.mean(counts)),
               "simulator/triangles": float(len(seq.street.static))}
    report = (f"## Simulator ({sensor.name}, seed {cfg.seed}, {len(seq)} frames, "
              f"{sensor.lasers}x{sensor.columns} rays)\n\n"
              "| measure | value |\n|---|---|\n"
              f"| frames per second | {1.0 / per_frame:.1f} |\n"
              f"| ms per frame | {1e3 * per_frame:.1f} |\n"
              f"| bare ray cast, ms per frame (baseline) | {1e3 * cast:.1f} |\n"
              f"| full sweep / bare ray cast | {per_frame / cast:.2f}x |\n"
              f"| scene build (s, once per sequence) | {build:.2f} |\n"
              f"| scene triangles | {len(seq.street.static)} |\n"
              f"| points per frame (mean) | {np.mean(counts):.0f} |\n")
    return metrics, report
