"""`python -m zoo.eval ckpts=[...] handcrafted=[fpfh,shot,3dsc] data=...`: the paper's Table I and ROC plot.

Scores the fixed test pairs of the data config with every checkpoint and handcrafted method, all through
the `Descriptor` interface, and writes `metrics.json` (`fpr95/<method>`, `auc/<method>`,
`ms_per_keypoint/<method>`, `fpr95_horizontal/<method>`, `fpr95_other/<method>`), `report.md` (method,
feature size, FPR95 %, ...), `results.csv` and `roc.png`. The false positives at the FPR95 threshold are
also counted apart for negative pairs of two keypoints on horizontal surfaces (road, pavement; config
key `surfaces`): on real drives they are a few percent of the negatives and about half of the learned
models' false positives.
A data config with one sequence split by spans (`data=folder`) is evaluated on the whole sequence; frames
a checkpoint was trained on are named in a warning. A checkpoint whose patch definition differs from
the data config's is refused (in an ensemble, `ckpts=[[RUN,RUN]]`, its first member's), but for its
`scales`: every checkpoint cuts its own patches from the scans at the test keypoints, so models of one
cube and of several scales are compared on the same pairs.
"""
from __future__ import annotations

import csv
import warnings
from pathlib import Path

import hydra
import numpy as np
import torch
from omegaconf import DictConfig
from torchmetrics.functional.classification import binary_auroc, binary_roc

from datamodules.configs import CONFIG_DIR
from zoo.cli.app import clean_errors, write_outputs
from zoo.descriptors.ensemble import Ensemble
from zoo.evaluation.data import check_patch, evaluation_data, overlapping_frames
from zoo.evaluation.methods import checkpoint_note, descriptors
from zoo.evaluation.observations import pair_scores
from zoo.models.metrics import fpr_at_tpr
from zoo.plots import roc_figure


@hydra.main(config_path=str(CONFIG_DIR), config_name="eval", version_base="1.3")
@clean_errors
def main(cfg: DictConfig) -> None:
    dm = evaluation_data(cfg.data)
    compared, sources = descriptors(cfg.ckpts, cfg.handcrafted, cfg.radius)
    for name, paths in sources.items():
        members = compared[name].members if isinstance(compared[name], Ensemble) else [compared[name]]
        check_patch(members[0], dm, paths[0])  # the data's patches must be the (first) member's
        for d, path in zip(members, paths):
            overlap = overlapping_frames(d, dm)
            if overlap:
                warnings.warn(f"{path} was trained on frames this evaluation scores: {'; '.join(overlap)}",
                              stacklevel=1)
    dm.prepare_data()
    arrays = dm.pair_arrays("test")
    pairs, labels = np.array(arrays["pairs"]), np.array(arrays["labels"])
    if cfg.max_pairs:
        pairs, labels = pairs[: cfg.max_pairs], labels[: cfg.max_pairs]
    scores, seconds, horizontal = pair_scores(compared, dm, pairs, surfaces=dict(cfg.surfaces))
    horizontal = torch.from_numpy(horizontal)
    run_dir = Path(cfg.paths.output_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    y = torch.from_numpy(labels)
    metrics, curves, rows = {}, {}, []
    for name, d in compared.items():
        s = torch.from_numpy(np.asarray(scores[name], np.float64))
        fpr95, auc = fpr_at_tpr(s, y), float(binary_auroc(s, y))
        flat, other = fpr_at_tpr(s, y, within=horizontal), fpr_at_tpr(s, y, within=~horizontal)
        fpr, tpr, _ = binary_roc(s, y)
        curves[name] = (fpr.numpy(), tpr.numpy())
        metrics |= {f"fpr95/{name}": fpr95, f"auc/{name}": auc, f"ms_per_keypoint/{name}": 1e3 * seconds[name],
                    f"fpr95_horizontal/{name}": flat, f"fpr95_other/{name}": other}
        rows.append((name, d.size, 100 * fpr95, auc, 1e3 * seconds[name], 100 * flat, 100 * other,
                     "; ".join(map(str, sources.get(name, [])))))
    roc_figure(curves, {n: metrics[f"fpr95/{n}"] for n in curves}).savefig(run_dir / "roc.png", dpi=110)
    with open(run_dir / "results.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["method", "feature_size", "fpr95_percent", "auc", "ms_per_keypoint",
                         "fpr95_horizontal_percent", "fpr95_other_percent", "checkpoint"])
        writer.writerows(rows)
    table = "\n".join(f"| {n} | {size} | {fpr:.2f} | {auc:.4f} | {ms:.3f} | {flat:.2f} | {other:.2f} |"
                      for n, size, fpr, auc, ms, flat, other, _ in rows)
    negatives = labels == 0
    share = 100 * horizontal.numpy()[negatives].mean() if negatives.any() else float("nan")
    note = checkpoint_note(sources)
    report = (f"# FPR95 on {len(pairs):,} fixed test pairs of {dm.name} (half matching)\n\n"
              f"| method | feature size | FPR95 (%) | AUC | ms per keypoint | horizontal (%) | other (%) |\n"
              f"|---|---|---|---|---|---|---|\n{table}\n\n"
              f"handcrafted radius {cfg.radius} m, same keypoints as the patches; time per keypoint includes "
              f"patch extraction or normals and neighbour search. Horizontal, other: the false-positive rate at "
              f"the method's FPR95 threshold among the negative pairs whose two keypoints both lie on a "
              f"horizontal surface (|normal . z| > {cfg.surfaces.min_up:g}, normals within "
              f"{cfg.surfaces.normal_radius:g} m; {share:.1f} % of the negatives), and among the rest.\n"
              f"{note}\n![ROC](roc.png)\n")
    write_outputs(run_dir, metrics, report)


if __name__ == "__main__":
    main()
