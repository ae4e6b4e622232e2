"""ICP pose estimation, chained and refined over `icp.window` frames (as `data.source.icp.window`): accuracy of
consecutive motions and of motions across the window against exact simulated poses, speed, and overlap
on a real recording."""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from hydra.utils import instantiate
from omegaconf import DictConfig

from datamodules.errors import DataError
from datamodules.scans.folder import FolderSequence
from datamodules.scans.icp import IcpParams, chain_poses, motion_errors, neighbour_share
from datamodules.scans.poses import relative_to_first


def run(cfg: DictConfig, data: DictConfig) -> tuple[dict[str, float], str]:
    if cfg.window < 2:
        raise DataError(f"icp.window={cfg.window}: must be >= 2 (refined over this many frames vs chained)")
    seq = instantiate(data.source)(seed=cfg.seed, frames=cfg.frames)
    points = [scan.points for scan in seq]
    exact = relative_to_first(seq.poses)
    metrics, rows = {}, []
    for method in cfg.methods:
        for window in (1, cfg.window):
            key = f"icp/{method}" + (f"/window{window}" if window > 1 else "")
            start = time.perf_counter()
            poses = chain_poses(points.__getitem__, len(points), IcpParams(method=method, window=window),
                                desc=f"ICP {method} window {window}")
            per_frame = (time.perf_counter() - start) / (len(points) - 1)
            trans, rot = motion_errors(poses, exact)
            far_t, far_r = motion_errors(poses, exact, cfg.window)
            metrics |= {f"{key}/s_per_frame": per_frame, f"{key}/trans_err_cm": 100 * trans.mean(),
                        f"{key}/rot_err_deg": rot.mean(), f"{key}/window_trans_err_cm": 100 * far_t.mean(),
                        f"{key}/window_rot_err_deg": far_r.mean()}
            rows.append(f"| {method} | {window} | {per_frame:.3f} | {100 * trans.mean():.2f} | {rot.mean():.4f} "
                        f"| {100 * far_t.mean():.2f} | {100 * far_t.max():.2f} | {far_r.mean():.4f} |")
    base = cfg.methods[0]
    report = (f"## ICP poses, simulated {seq.sensor} sequence (seed {cfg.seed}, {len(points)} frames)\n\n"
              f"Errors of the motions from frame t to t+1 and to t+{cfg.window} (a tracking window) against the "
              "exact poses; window = frames registered to each frame before the pose-graph refinement "
              "(1: chained only).\n\n"
              f"| method | window | s/frame | t+1 trans err (cm) | t+1 rot err (deg) | t+{cfg.window} trans err mean "
              f"(cm) | max (cm) | t+{cfg.window} rot err (deg) |\n|---|---|---|---|---|---|---|---|\n"
              + "\n".join(rows) + "\n")
    for method in cfg.methods:
        refined, chained = metrics[f"icp/{method}/window{cfg.window}/s_per_frame"], metrics[f"icp/{method}/s_per_frame"]
        report += (f"\n{method}: refined over {cfg.window} frames takes {refined / chained:.2f}x the time of "
                   f"chained, {chained / metrics[f'icp/{base}/s_per_frame']:.2f}x {base} chained.\n")
    if cfg.real_root and Path(cfg.real_root).is_dir():
        metrics |= _real(Path(cfg.real_root), cfg)
        report += (f"\n## ICP poses, real recording `{Path(cfg.real_root).name}`\n\n"
                   f"{metrics['icp/real/frames']:.0f} frames ({base}). Share of points of frame t with a "
                   f"neighbour within {cfg.radius} m in frame t+{cfg.window}:\n\n| poses | s/frame | share |\n"
                   f"|---|---|---|\n| identity (baseline) | - | {metrics['icp/real/share_identity']:.3f} |\n"
                   f"| chained | {metrics['icp/real/s_per_frame']:.3f} | {metrics['icp/real/share']:.3f} |\n"
                   f"| refined, window {cfg.window} | {metrics['icp/real/window/s_per_frame']:.3f} | "
                   f"{metrics['icp/real/window/share']:.3f} |\n")
    return metrics, report


def _real(root: Path, cfg: DictConfig) -> dict[str, float]:
    seq = FolderSequence(root, cache_dir=None)
    points = [seq.load(i, np.eye(4)).points for i in range(len(seq))]
    pairs = range(len(points) - cfg.window)
    out = {"icp/real/frames": float(len(points)), "icp/real/share_identity": float(
        np.mean([neighbour_share(points[i], points[i + cfg.window], cfg.radius) for i in pairs]))}
    for window, key in ((1, "icp/real"), (cfg.window, "icp/real/window")):
        start = time.perf_counter()
        poses = chain_poses(points.__getitem__, len(points), IcpParams(method=cfg.methods[0], window=window),
                            desc=f"ICP real window {window}")
        out[f"{key}/s_per_frame"] = (time.perf_counter() - start) / (len(points) - 1)
        world = [p.astype(np.float64) @ T[:3, :3].T + T[:3, 3] for p, T in zip(points, poses)]
        out[f"{key}/share"] = float(np.mean([neighbour_share(world[i], world[i + cfg.window], cfg.radius)
                                             for i in pairs]))
    return out
