"""`python -m zoo.match a=FILE b=FILE [model=NAME | ckpt=RUN | handcrafted=fpfh] [out=DIR] [truth=FILE]`:
register two of your own scans with a descriptor (`zoo.registration.pair.register`), no ground truth needed.

Writes `transform.txt` (4x4, maps b's points into a's frame), `matches.csv` (the matched keypoints, their
scores, RANSAC's inlier flag), `report.md`, `metrics.json`, `alignment.png` (both scans from above, before
and after) and `matches.png` (the correspondences). With `truth=FILE` the report gives the errors against
it. A result that cannot be trusted (fewer than `min_inliers` RANSAC inliers, or an ICP fitness under
`min_fitness`) exits with status 1 and one line, the outputs written all the same.
"""
from __future__ import annotations

import csv
import sys
from dataclasses import fields
from pathlib import Path

import hydra
import numpy as np
from omegaconf import DictConfig

from datamodules.configs import CONFIG_DIR
from datamodules.errors import DataError
from datamodules.params import config_params
from datamodules.scans.inputs import read_scan
from datamodules.scans.poses import read_matrix
from zoo.cli.app import clean_errors, write_outputs
from zoo.descriptors.base import Descriptor
from zoo.descriptors.inference import Plan
from zoo.descriptors.pretrained import DEFAULT, PREFIX
from zoo.plots import matches_figure, scan_pair_figure
from zoo.registration.motion import RansacParams, motion_errors, transform
from zoo.registration.pair import Registration, RegistrationParams, register


def descriptor(cfg: DictConfig) -> tuple[Descriptor, str]:
    """The descriptor asked for (one of model, ckpt, handcrafted; none: the default shipped model) and how
    the report names it."""
    given = [k for k in ("model", "ckpt", "handcrafted") if cfg.get(k)]
    if len(given) > 1:
        raise DataError(f"{' and '.join(given)}: give one of model=NAME, ckpt=RUN and handcrafted=NAME")
    keypoints = {k: v for k, v in cfg.keypoints.items() if v is not None} or None
    if cfg.handcrafted:
        return Descriptor.handcrafted(cfg.handcrafted, cfg.radius, keypoints), f"{cfg.handcrafted} (radius {cfg.radius} m)"
    options = dict(cfg.inference)
    known = [f.name for f in fields(Plan)]
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise DataError(f"inference.{unknown[0]}: not an inference option; choose from "
                        f"{', '.join(f'inference.{k}' for k in known)}")
    source = cfg.ckpt or f"{PREFIX}{cfg.model or DEFAULT}"
    return Descriptor.load(source, keypoints=keypoints, **options), str(source)


def write_matches(path: Path, r: Registration) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["b_x", "b_y", "b_z", "a_x", "a_y", "a_z", "score", "inlier"])
        for s, t, score, inlier in zip(r.source, r.target, r.matches.scores, r.inliers):
            writer.writerow([*(f"{v:.4f}" for v in (*s, *t)), f"{score:.5g}", int(inlier)])


def distrust(r: Registration, cfg: DictConfig) -> str | None:
    """Why the registration is not to be trusted, or None."""
    if not np.isfinite(r.transform).all():
        return f"RANSAC found no motion among {len(r.matches)} matches"
    if r.inliers.sum() < cfg.min_inliers:
        return f"{r.inliers.sum()} RANSAC inliers of {len(r.matches)} matches, fewer than min_inliers={cfg.min_inliers}"
    if not r.fitness >= cfg.min_fitness:
        return f"fitness {r.fitness:.3f} (share of b's points within {cfg.registration.icp_distance} m of a's), " \
               f"under min_fitness={cfg.min_fitness}"
    return None


def against(errors: tuple[float, float], truth: str, params: RegistrationParams) -> str:
    """The errors against the `truth` file and the verdict, in one line."""
    verdict = "correct" if params.correct(*errors) else "wrong"
    return (f"against {truth}: translation error {100 * errors[0]:.1f} cm, rotation error {errors[1]:.3f} deg: "
            f"**{verdict}** (correct is under {params.max_rte:g} m and {params.max_rre:g} deg)")


def report(cfg: DictConfig, params: RegistrationParams, name: str, r: Registration,
           errors: tuple[float, float] | None, problem: str | None) -> tuple[dict[str, float], str]:
    metrics = {"keypoints_a": len(r.keypoints_a), "keypoints_b": len(r.keypoints_b), "matches": len(r.matches),
               "inliers": int(r.inliers.sum()), "fitness": r.fitness, "rmse": r.rmse, "trusted": float(problem is None),
               "turn": r.turn, **{f"seconds/{k}": v for k, v in r.timings.items()}, "seconds": r.seconds}
    lines = [f"# {cfg.a} [{cfg.a_index}] <- {cfg.b} [{cfg.b_index}]\n", f"descriptor: {name}\n",
             f"**{'not trusted: ' + problem if problem else 'registered'}**\n",
             "| keypoints a / b | matches | RANSAC inliers | ICP fitness | ICP RMSE (m) | seconds |",
             "|---|---|---|---|---|---|",
             f"| {len(r.keypoints_a)} / {len(r.keypoints_b)} | {len(r.matches)} | {r.inliers.sum()} | "
             f"{r.fitness:.3f} | {r.rmse:.3f} | {r.seconds:.1f} |\n",
             "seconds by stage: " + ", ".join(f"{k} {v:.2f}" for k, v in r.timings.items()) + "\n",
             *([f"b's scene frame registered turned by {r.turn:+d} quarter turn(s) counter-clockwise "
                "(of registration.turns tried)\n"] if r.turn else []),
             "transform (maps b's points into a's frame, `transform.txt`):\n", "```",
             np.array2string(r.transform, precision=5, suppress_small=True), "```\n"]
    if errors is not None:
        metrics |= {"rte_m": errors[0], "rre_deg": errors[1], "correct": float(params.correct(*errors))}
        lines.append(f"{against(errors, cfg.truth, params)}\n")
    lines += ["![alignment](alignment.png)\n", "![matches](matches.png)\n"]
    return metrics, "\n".join(lines)


@hydra.main(config_path=str(CONFIG_DIR), config_name="match", version_base="1.3")
@clean_errors
def main(cfg: DictConfig) -> None:
    d, name = descriptor(cfg)
    a, b = (read_scan(cfg[k], cfg[f"{k}_index"], cfg.topic, k, cfg.intensity_field) for k in ("a", "b"))
    params = config_params(RegistrationParams, cfg.registration, "registration")
    r = register(d, a, b, None, config_params(RansacParams, cfg.ransac, "ransac"), params)
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    np.savetxt(out / "transform.txt", r.transform, fmt="%.9f")
    write_matches(out / "matches.csv", r)
    errors = None
    if cfg.truth:
        t_e, r_e = motion_errors(r.transform, read_matrix(Path(cfg.truth)))
        errors = (t_e, float(np.degrees(r_e)))
    moved = transform(r.transform, b.points) if np.isfinite(r.transform).all() else None
    scan_pair_figure(a.points, b.points, moved, f"{name}: scan b onto scan a").savefig(out / "alignment.png", dpi=90)
    matches_figure(a.points, b.points, r.target, r.source, r.inliers,
                   f"{len(r.matches)} matches, {r.inliers.sum()} RANSAC inliers").savefig(out / "matches.png", dpi=90)
    problem = distrust(r, cfg)
    write_outputs(out, *report(cfg, params, name, r, errors, problem))
    print(f"outputs written to {out}")
    if errors is not None:
        print(against(errors, cfg.truth, params).replace("**", ""))
    if problem:
        print(f"error: registration not trusted: {problem} (see {out / 'report.md'})", file=sys.stderr)
        sys.exit(1)
