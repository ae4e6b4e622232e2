"""`python -m zoo.simulate out=DIR sensor=hdl64e frames=N seed=S`: one simulated sequence, KITTI odometry layout."""
from __future__ import annotations

from pathlib import Path

import hydra
import numpy as np
from hydra.utils import instantiate
from omegaconf import DictConfig
from tqdm import tqdm

from datamodules.configs import CONFIG_DIR
from datamodules.scans.kitti import write_odometry
from zoo.cli.app import clean_errors, write_outputs


@hydra.main(config_path=str(CONFIG_DIR), config_name="simulate", version_base="1.3")
@clean_errors
def main(cfg: DictConfig) -> None:
    sequence = instantiate(cfg.data.source)(seed=cfg.seed, frames=cfg.frames)
    seq_dir = write_odometry(sequence, cfg.out, cfg.sequence,
                             progress=lambda s: tqdm(s, desc=f"simulate {sequence.name}", unit="frame"))
    counts = np.array([f.stat().st_size // 16 for f in sorted((seq_dir / "velodyne").glob("*.bin"))])
    metrics = {"frames": len(counts), "points_mean": float(counts.mean()), "points_min": int(counts.min()),
               "points_max": int(counts.max())}
    report = (f"# Simulated sequence {cfg.sequence}\n\nsensor {sequence.sensor}, seed {cfg.seed}, "
              f"{len(counts)} frames at {sequence.rate_hz:g} Hz, written to `{Path(cfg.out).resolve()}`\n\n"
              f"points per frame: mean {counts.mean():.0f}, min {counts.min()}, max {counts.max()}\n")
    write_outputs(cfg.paths.output_dir, metrics, report)


if __name__ == "__main__":
    main()
