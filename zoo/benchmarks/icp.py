"""ICP pose estimation: accuracy against exact simulated poses, speed, and overlap on a real recording."""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from hydra.utils import instantiate
from omegaconf import DictConfig

from datamodules.scans.folder import FolderSequence
from datamodules.scans.icp import IcpParams, chain_poses, motion_errors, neighbour_share
from datamodules.scans.poses import relative_to_first


def run(cfg: DictConfig, data: DictConfig) -> tuple[dict[str, float], str]:
    seq = instantiate(data.source)(seed=cfg.seed, frames=cfg.frames)
    points = [scan.points for scan in seq]
    exact = relative_to_first(seq.poses)
    metrics, rows = {}, []
    for method in cfg.methods:
        start = time.perf_counter()
        poses = chain_poses(points.__getitem__, len(points), IcpParams(method=method), desc=f"ICP {method}")
        per_frame = (time.perf_counter() - start) / (len(points) - 1)
        trans, rot = motion_errors(poses, exact)
        metrics |= {f"icp/{method}/s_per_frame": per_frame, f"icp/{method}/trans_err_cm": 100 * trans.mean(),
                    f"icp/{method}/rot_err_deg": rot.mean()}
        rows.append(f"| {method} | {per_frame:.3f} | {100 * trans.mean():.2f} | {100 * trans.max():.2f} "
                    f"| {rot.mean():.4f} | {rot.max():.4f} |")
    base = cfg.methods[0]
    report = (f"## ICP poses, simulated {seq.sensor} sequence (seed {cfg.seed}, {len(points)} frames)\n\n"
              "| method | s/frame | trans err mean (cm) | max (cm) | rot err mean (deg) | max (deg) |\n"
              "|---|---|---|---|---|---|\n" + "\n".join(rows) + "\n")
    for method in cfg.methods[1:]:
        ratio = metrics[f"icp/{method}/s_per_frame"] / metrics[f"icp/{base}/s_per_frame"]
        report += f"\n{method} takes {ratio:.2f}x the time of {base}.\n"
    if cfg.real_root and Path(cfg.real_root).is_dir():
        metrics |= _real(Path(cfg.real_root), cfg)
        report += (f"\n## ICP poses, real recording `{Path(cfg.real_root).name}`\n\n"
                   f"{metrics['icp/real/frames']:.0f} frames, {metrics['icp/real/s_per_frame']:.3f} s/frame "
                   f"({base}). Share of points of frame t with a neighbour within {cfg.radius} m in frame "
                   f"t+{cfg.gap}: {metrics['icp/real/share']:.3f} with the estimated poses, "
                   f"{metrics['icp/real/share_identity']:.3f} with identity poses (baseline).\n")
    return metrics, report


def _real(root: Path, cfg: DictConfig) -> dict[str, float]:
    seq = FolderSequence(root, icp=IcpParams(method=cfg.methods[0]), cache_dir=None)
    points = [seq.load(i, np.eye(4)).points for i in range(len(seq))]
    start = time.perf_counter()
    poses = chain_poses(points.__getitem__, len(points), seq.icp, desc="ICP real")
    per_frame = (time.perf_counter() - start) / (len(points) - 1)
    world = [p.astype(np.float64) @ T[:3, :3].T + T[:3, 3] for p, T in zip(points, poses)]
    pairs = range(len(points) - cfg.gap)
    share = np.mean([neighbour_share(world[i], world[i + cfg.gap], cfg.radius) for i in pairs])
    ident = np.mean([neighbour_share(points[i], points[i + cfg.gap], cfg.radius) for i in pairs])
    return {"icp/real/frames": float(len(points)), "icp/real/s_per_frame": per_frame,
            "icp/real/share": float(share), "icp/real/share_identity": float(ident)}
