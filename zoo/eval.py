"""`python -m zoo.eval ckpts=[...] handcrafted=[fpfh,shot,3dsc] data=...`: the paper's Table I and ROC plot.

Scores the fixed test pairs of the data config with every checkpoint and handcrafted method, and writes
`metrics.json` (`fpr95/<method>`, `auc/<method>`), `report.md` (method, feature size, FPR95 %),
`results.csv` and `roc.png`. A data config with one sequence split by spans (`data=folder`) is
evaluated on the whole sequence.
"""
from __future__ import annotations

import csv
from pathlib import Path

import hydra
import numpy as np
import torch
from hydra.utils import instantiate
from omegaconf import DictConfig, open_dict
from torchmetrics.functional.classification import binary_auroc, binary_roc

from datamodules.datamodule import PatchPairDataModule
from datamodules.errors import DataError
from datamodules.patches import CHANNELS
from zoo.app import check_choices, clean_errors, write_outputs
from zoo.checkpoints import describe, load_module
from zoo.descriptors import handcrafted_scores, learned_scores
from zoo.handcrafted import DESCRIPTORS
from zoo.metrics import fpr_at_tpr
from zoo.plots import roc_figure


def checkpoint_files(entries: list[str]) -> list[Path]:
    """Checkpoint paths from files and run or multirun directories."""
    files = []
    for entry in entries:
        path = Path(entry)
        if path.is_dir():
            found = sorted(path.rglob("checkpoints/best.ckpt"))
            if not found:
                raise DataError(f"{path}: no checkpoints/best.ckpt below this directory (ckpts)")
            files += found
        else:
            files.append(path)
    return files


def method_name(hparams: dict) -> str:
    channels = hparams.get("channels") or CHANNELS
    return describe(hparams) + ("" if len(channels) == 2 else f" ({'+'.join(channels)} only)")


@hydra.main(config_path="../conf", config_name="eval", version_base="1.3")
@clean_errors
def main(cfg: DictConfig) -> None:
    check_choices(cfg.handcrafted, DESCRIPTORS, "handcrafted")
    if cfg.data.get("name") == "folder":
        with open_dict(cfg):
            cfg.data.sequences = {"train": [], "val": [], "test": [cfg.data.root]}
    modules = [(load_module(f), f) for f in checkpoint_files(cfg.ckpts)]
    dm: PatchPairDataModule = instantiate(cfg.data)
    dm.prepare_data()
    arrays = dm.pair_arrays("test")
    pairs, labels = np.array(arrays["pairs"]), np.array(arrays["labels"])
    if cfg.max_pairs:
        pairs, labels = pairs[: cfg.max_pairs], labels[: cfg.max_pairs]
    results = {}
    for module, path in modules:
        name = method_name(module.hparams)
        if name in results:  # the same model type twice: tell the rows apart by run directory
            name = f"{name} [{path.parent.parent.name}]"
        results[name] = (learned_scores(module, dm, pairs), module.descriptor_size, None, str(path))
    for method in cfg.handcrafted:
        scores, seconds = handcrafted_scores(method, dm, pairs, cfg.radius)
        results[method.upper()] = (scores, DESCRIPTORS[method][1], seconds, "")
    run_dir = Path(cfg.paths.output_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    y = torch.from_numpy(labels)
    metrics, curves, rows = {}, {}, []
    for name, (scores, size, seconds, source) in results.items():
        s = torch.from_numpy(np.asarray(scores, np.float64))
        fpr95, auc = fpr_at_tpr(s, y), float(binary_auroc(s, y))
        fpr, tpr, _ = binary_roc(s, y)
        curves[name] = (fpr.numpy(), tpr.numpy())
        metrics |= {f"fpr95/{name}": fpr95, f"auc/{name}": auc}
        if seconds is not None:
            metrics[f"ms_per_keypoint/{name}"] = 1e3 * seconds
        rows.append((name, size, 100 * fpr95, auc, source))
    roc_figure(curves, {n: metrics[f"fpr95/{n}"] for n in curves}).savefig(run_dir / "roc.png", dpi=110)
    with open(run_dir / "results.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["method", "feature_size", "fpr95_percent", "auc", "checkpoint"])
        writer.writerows(rows)
    table = "\n".join(f"| {n} | {size} | {fpr:.2f} | {auc:.4f} |" for n, size, fpr, auc, _ in rows)
    report = (f"# FPR95 on {len(pairs):,} fixed test pairs of {dm.name} (half matching)\n\n"
              f"| method | feature size | FPR95 (%) | AUC |\n|---|---|---|---|\n{table}\n\n"
              f"handcrafted radius {cfg.radius} m, same keypoints as the patches.\n\n![ROC](roc.png)\n")
    write_outputs(run_dir, metrics, report)


if __name__ == "__main__":
    main()
