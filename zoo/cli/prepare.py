"""`python -m zoo.prepare data=...`: run only the extraction and report what it produced.

Writes into the run directory `poses.txt` (the poses used for the first sequence, all of its frames
where the splits are spans of one folder: KITTI rows in the sensor frame relative to its first frame,
ICP estimates where the source had none, to pass back as `data.poses=`), `metrics.json`, `report.md`
and `pairs.png` (sample positive and negative patch pairs, both channels), and prints the raw-patch L2
baseline FPR95 on the test pairs: what a learned descriptor must beat. With `data=mix`, each part
writes these into a folder of the run named for the part.
"""
from __future__ import annotations

from pathlib import Path

import hydra
import numpy as np
import torch
from hydra.utils import instantiate
from omegaconf import DictConfig

from datamodules.configs import CONFIG_DIR
from datamodules.datamodule import SPLITS, PatchPairDataModule
from datamodules.mix import MixDataModule
from datamodules.patches import channel_names
from datamodules.scans.poses import relative_to_first, write_poses
from datamodules.scans.span import FrameSpan
from zoo.cli.app import clean_errors, write_outputs
from zoo.models.metrics import fpr_at_tpr
from zoo.plots import patch_pairs_figure


def raw_l2_fpr95(dm: PatchPairDataModule, split: str = "test", chunk: int = 4096) -> float:
    """FPR95 of minus the L2 distance between the decoded raw patches of the fixed pairs."""
    arrays, store = dm.pair_arrays(split), dm.store(split)
    pairs = arrays["pairs"]
    dist = np.concatenate([torch.linalg.vector_norm((store[p[:, 0]] - store[p[:, 1]]).flatten(1), dim=1).numpy()
                           for p in np.array_split(pairs, max(1, len(pairs) // chunk))])
    return fpr_at_tpr(torch.from_numpy(-dist), torch.from_numpy(np.array(arrays["labels"])))


def sample_figure(dm: PatchPairDataModule, split: str, count: int, path: Path) -> None:
    arrays, store = dm.pair_arrays(split), dm.store(split)
    rng = np.random.default_rng(0)
    pos = rng.choice(np.flatnonzero(arrays["labels"] == 1), count // 2, replace=False)
    neg = rng.choice(np.flatnonzero(arrays["labels"] == 0), count - count // 2, replace=False)
    pick = arrays["pairs"][np.r_[pos, neg]]
    fig = patch_pairs_figure(store[pick[:, 0]].numpy(), store[pick[:, 1]].numpy(),
                             arrays["labels"][np.r_[pos, neg]], channels=channel_names(dm.channels, dm.patch))
    fig.savefig(path, dpi=80)


@hydra.main(config_path=str(CONFIG_DIR), config_name="prepare", version_base="1.3")
@clean_errors
def main(cfg: DictConfig) -> None:
    dm = instantiate(cfg.data)
    run_dir = Path(cfg.paths.output_dir)
    if isinstance(dm, MixDataModule):  # each part on its own, into a folder of the run named for it
        for key, part in dm.parts.items():
            prepare(part, run_dir / key, cfg.sample_pairs)
    else:
        prepare(dm, run_dir, cfg.sample_pairs)


def prepare(dm: PatchPairDataModule, run_dir: Path, sample_pairs: int) -> None:
    """Extract `dm` and write its outputs into `run_dir`."""
    dm.prepare_data()
    run_dir.mkdir(parents=True, exist_ok=True)
    first = next(dm.build(split)[0] for split in SPLITS if dm.sequences[split])
    whole = first.base if isinstance(first, FrameSpan) else first
    write_poses(run_dir / "poses.txt", relative_to_first(whole.poses))
    s = dm.stats
    total = {k: sum(s[split].get(k, 0) for split in SPLITS) for k in ("keypoints", "tracks", "patches")}
    metrics = {**total, "positives": s["train"].get("positives", 0), "negatives": s["train"].get("negatives", 0),
               "test_pairs": s["test"].get("pairs", 0), "extraction_seconds": s["extraction_seconds"],
               "patches_per_second": total["patches"] / max(s["extraction_seconds"], 1e-9),
               "track_survival": total["tracks"] / max(total["keypoints"], 1),
               "cache_megabytes": sum(f.stat().st_size for f in dm.cache_dir.rglob("*") if f.is_file()) / 2**20}
    rows = ["| split | sequences | keypoints | tracks | patches | positives | pairs |", "|---|---|---|---|---|---|---|"]
    rows += [f"| {split} | {s[split]['sequences']} | {s[split]['keypoints']} | {s[split]['tracks']} | "
             f"{s[split]['patches']} | {s[split].get('positives', 0)} | {s[split].get('pairs', 0)} |"
             for split in SPLITS]
    report = [f"# Extraction: {dm.name}\n", f"cache: `{dm.cache_dir}` ({metrics['cache_megabytes']:.0f} MB)\n",
              *rows, "", f"extraction took {s['extraction_seconds']:.1f} s when the cache was built; "
              f"tracks / keypoints: {metrics['track_survival']:.3f}"]
    agreement = [s[split]["exact_agreement"] for split in SPLITS if "exact_agreement" in s[split]]
    if agreement:
        metrics["exact_agreement"] = float(np.mean(agreement))
        report.append(f"\ntracked matches that are true correspondences (simulator): {metrics['exact_agreement']:.3f}")
    for split in ("test", "val"):
        if s[split].get("pairs"):
            metrics[f"{split}/raw_l2_fpr95"] = raw_l2_fpr95(dm, split)
            fpr95 = 100 * metrics[f"{split}/raw_l2_fpr95"]
            report.append(f"\nraw-patch L2 baseline on the {split} pairs: FPR95 = {fpr95:.2f} %")
            sample_figure(dm, split, sample_pairs, run_dir / "pairs.png")
            report.append(f"\n![sample {split} pairs](pairs.png)")
            break
    write_outputs(run_dir, metrics, "\n".join(report) + "\n")


if __name__ == "__main__":
    main()
