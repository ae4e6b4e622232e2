"""`python -m zoo.align ckpts=[...] handcrafted=[fpfh,shot,3dsc] data=... sensor=...`: object alignment,
the paper's Tables II and III.

Pairs of scans t and t+`gap` of the data config's test sequences (a folder: all its frames); in each, the
static objects of `zoo.evaluation.objects` (simulator instances, or DBSCAN clusters kept static by the ground-truth
motion). Keypoints: uniform sampling (leaf `keypoint_radius`) on each object's points in both scans;
descriptors from the full scan around them (`Descriptor.describe`); each keypoint of the object in scan t
is matched to its best keypoint of the object in scan t+gap (`Descriptor.match(mutual=False)`). The motion
from scan t's sensor frame into scan t+gap's comes from all raw correspondences (least squares) and from
Open3D's correspondence RANSAC; t_e and r_e are its errors against the ground truth, in that frame.
Writes `metrics.json` (`align/<method>/raw_te_mean`, `..._std`, `raw_re_*`, `ransac_*`, `match_seconds`,
`raw_failures`, `ransac_failures`), `report.md` (Table III's shape, and Table II for the method with the
lowest mean raw t_e), `results.csv` (a row per method and object) and `object_<k>.png` before / after figures.
"""
from __future__ import annotations

import csv
import time
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import hydra
import numpy as np
from omegaconf import DictConfig
from tqdm import tqdm

from datamodules.configs import CONFIG_DIR
from datamodules.errors import DataError
from datamodules.keypoints import uniform_sample
from datamodules.params import config_params
from datamodules.scans.scan import Scan
from datamodules.scans.sequence import ScanSequence
from zoo.cli.app import clean_errors, write_outputs
from zoo.descriptors.base import Descriptor, Features
from zoo.evaluation.data import evaluation_data
from zoo.evaluation.methods import checkpoint_note, descriptors
from zoo.evaluation.objects import ObjectParams, SceneObject, object_source, static_objects
from zoo.plots import alignment_figure
from zoo.registration.motion import RansacParams, kabsch, motion_errors, ransac, transform

ERRORS = ("raw_te", "raw_re", "ransac_te", "ransac_re")


class Observed(NamedTuple):
    """An object of a pair of scans, its true motion (scan t -> scan t+gap) and, for the plotted ones,
    its points in both scans."""

    sequence: str
    frames: tuple[int, int]
    object: SceneObject
    truth: np.ndarray
    points: tuple[np.ndarray, np.ndarray] | None


@dataclass(frozen=True)
class ObjectAlignment:
    """One object aligned by one descriptor: its correspondences `src` (scan t) -> `dst` (scan t+gap),
    the raw and RANSAC motions (NaN where none was found), RANSAC's inlier mask, keypoint counts and the
    seconds `match` took."""

    src: np.ndarray
    dst: np.ndarray
    raw: np.ndarray
    ransac: np.ndarray
    inliers: np.ndarray
    keypoints: tuple[int, int]
    match_seconds: float

    def errors(self, truth: np.ndarray) -> tuple[float, float, float, float]:
        """(raw t_e, raw r_e, RANSAC t_e, RANSAC r_e) against the true motion."""
        return (*motion_errors(self.raw, truth), *motion_errors(self.ransac, truth))


def object_keypoints(scan: Scan, index: np.ndarray, radius: float) -> np.ndarray:
    """(K, 3) keypoints uniformly sampled on the points `index` of a scan."""
    points = scan.points[index]
    return points[uniform_sample(points, radius)].astype(np.float64)


def align_objects(d: Descriptor, a: Scan, b: Scan, objects: list[SceneObject], radius: float,
                  params: RansacParams) -> list[ObjectAlignment]:
    """Align each object of scans a and b with descriptor `d` (one `describe` call per scan)."""
    if not objects:
        return []
    keys = [[object_keypoints(scan, getattr(o, side), radius) for o in objects] for scan, side in ((a, "a"), (b, "b"))]
    described = [d.describe(scan, np.concatenate(k)) for scan, k in zip((a, b), keys)]
    splits = [np.cumsum([len(x) for x in k])[:-1] for k in keys]
    parts = [[Features(p, q, f.method, f.patch) for p, q in zip(np.split(f.keypoints, s), np.split(f.descriptors, s))]
             for f, s in zip(described, splits)]
    out = []
    for fa, fb in zip(*parts):
        start = time.perf_counter()
        m = d.match(fa, fb, mutual=False)
        seconds = time.perf_counter() - start
        src, dst = fa.keypoints[m.a], fb.keypoints[m.b]
        motion, inliers = ransac(src, dst, params)
        out.append(ObjectAlignment(src, dst, kabsch(src, dst), motion, inliers, (len(fa), len(fb)), seconds))
    return out


def check_config(cfg: DictConfig) -> None:
    """The run's own keys: one clear error for a nonsensical value."""
    for key in ("gap", "stride"):
        if not isinstance(cfg[key], int) or cfg[key] < 1:
            raise DataError(f"{key}={cfg[key]}: must be an integer >= 1 (frames)")
    if not cfg.keypoint_radius > 0:
        raise DataError(f"keypoint_radius={cfg.keypoint_radius}: the sampling leaf must be > 0 (m)")
    if cfg.max_objects is not None and cfg.max_objects < 1:
        raise DataError(f"max_objects={cfg.max_objects}: must be >= 1, or null for all")


def mean_std(values: np.ndarray) -> tuple[float, float]:
    """Mean and standard deviation of the finite values (NaN, NaN if none)."""
    finite = values[np.isfinite(values)]
    return (float(finite.mean()), float(finite.std())) if len(finite) else (float("nan"), float("nan"))


def collect(cfg: DictConfig, compared: dict[str, Descriptor], sequences: list[ScanSequence], params: ObjectParams,
            ransac_params: RansacParams) -> tuple[list[Observed], dict[str, list[ObjectAlignment]], set[str]]:
    """The objects of every pair (up to `max_objects`), each method's alignments of them, and the object
    sources used ('ids', 'clusters')."""
    pairs = [(seq, t) for seq in sequences for t in range(0, len(seq) - cfg.gap, cfg.stride)]
    if not pairs:
        raise DataError(f"gap={cfg.gap}: no two frames that far apart in the test sequences "
                        f"({', '.join(f'{s.name}: {len(s)} frames' for s in sequences)})")
    seen: list[Observed] = []
    aligned: dict[str, list[ObjectAlignment]] = {name: [] for name in compared}
    sources: set[str] = set()
    bar = tqdm(pairs, desc="align", unit="pair")
    for seq, t in bar:
        if cfg.max_objects and len(seen) >= cfg.max_objects:
            break
        a, b = seq[t], seq[t + cfg.gap]
        truth = np.linalg.inv(b.pose) @ a.pose
        classes = getattr(getattr(seq, "base", seq), "object_classes", None)  # the simulator's, also through spans
        sources.add(object_source(params, a, classes))
        objects = static_objects(a, b, truth, params, classes)[: cfg.max_objects and cfg.max_objects - len(seen)]
        seen += [Observed(seq.name, (t, t + cfg.gap), o, truth,
                          (a.points[o.a], b.points[o.b]) if len(seen) + k < cfg.plots else None)
                 for k, o in enumerate(objects)]
        for name, d in compared.items():
            aligned[name] += align_objects(d, a, b, objects, cfg.keypoint_radius, ransac_params)
        bar.set_postfix(objects=len(seen))
    bar.close()
    if not seen:
        raise DataError(f"no static object of {params.min_points}-{params.max_points} points in {len(pairs)} "
                        "pairs of scans; widen objects.min_points / max_points or change objects.classes")
    return seen, aligned, sources


@hydra.main(config_path=str(CONFIG_DIR), config_name="align", version_base="1.3")
@clean_errors
def main(cfg: DictConfig) -> None:
    dm = evaluation_data(cfg.data)
    check_config(cfg)
    compared, files = descriptors(cfg.ckpts, cfg.handcrafted, cfg.radius)
    params = config_params(ObjectParams, cfg.objects, "objects")
    ransac_params = config_params(RansacParams, cfg.ransac, "ransac")
    seen, aligned, sources = collect(cfg, compared, dm.build("test"), params, ransac_params)
    run_dir = Path(cfg.paths.output_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    errors = {name: np.array([r.errors(o.truth) for r, o in zip(rows, seen)]) for name, rows in aligned.items()}
    metrics = summary(errors, aligned)
    raw = {name: metrics[f"align/{name}/raw_te_mean"] for name in compared}
    best = min(raw, key=lambda name: raw[name] if np.isfinite(raw[name]) else np.inf)
    write_csv(run_dir / "results.csv", seen, aligned, errors)
    figures = []
    for k, (o, r) in enumerate(zip(seen[: cfg.plots], aligned[best])):
        a, b = o.points
        after = None if np.isnan(r.ransac).any() else transform(r.ransac, a)
        title = (f"{best}: {o.object.label} {o.object.id}, {o.sequence} frames {o.frames[0]} and {o.frames[1]}; "
                 "after: RANSAC motion")
        figures.append(f"object_{k:02d}.png")
        alignment_figure(a, b, after, r.src, r.dst, r.inliers, title).savefig(run_dir / figures[-1], dpi=100)
    text = report(cfg, f"{dm.name} ({cfg.sensor.name})", params, sources, ransac_params, seen, aligned[best], errors,
                  metrics, best, figures, checkpoint_note(files))
    write_outputs(run_dir, metrics, text)


def summary(errors: dict[str, np.ndarray], aligned: dict[str, list[ObjectAlignment]]) -> dict[str, float]:
    """The metrics: per method, mean and std of each error over the objects where a motion was found,
    mean matching seconds per object, failure counts."""
    metrics: dict[str, float] = {"align/objects": len(next(iter(errors.values())))}
    for name, e in errors.items():
        for k, key in enumerate(ERRORS):
            metrics[f"align/{name}/{key}_mean"], metrics[f"align/{name}/{key}_std"] = mean_std(e[:, k])
        metrics[f"align/{name}/match_seconds"] = float(np.mean([r.match_seconds for r in aligned[name]]))
        metrics[f"align/{name}/raw_failures"] = int(np.isnan(e[:, 0]).sum())
        metrics[f"align/{name}/ransac_failures"] = int(np.isnan(e[:, 2]).sum())
    return metrics


def write_csv(path: Path, seen: list[Observed], aligned: dict[str, list[ObjectAlignment]],
              errors: dict[str, np.ndarray]) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["method", "sequence", "frame_a", "frame_b", "object", "class", "points_a", "points_b",
                         "keypoints_a", "keypoints_b", *ERRORS, "ransac_inliers", "match_seconds"])
        for name, rows in aligned.items():
            for o, r, e in zip(seen, rows, errors[name]):
                writer.writerow([name, o.sequence, *o.frames, o.object.id, o.object.label, len(o.object.a),
                                 len(o.object.b), *r.keypoints, *(f"{x:.4f}" for x in e), int(r.inliers.sum()),
                                 f"{r.match_seconds:.5f}"])


def report(cfg: DictConfig, data: str, params: ObjectParams, sources: set[str], ransac_params: RansacParams,
           seen: list[Observed], best_rows: list[ObjectAlignment], errors: dict[str, np.ndarray],
           metrics: dict[str, float], best: str, figures: list[str], note: str) -> str:
    """Table III's shape (every method, mean ± std), then `note`, then Table II (each object, the best
    method)."""
    def pm(name: str, key: str) -> str:
        return f"{metrics[f'align/{name}/{key}_mean']:.3f} ± {metrics[f'align/{name}/{key}_std']:.3f}"

    table = "\n".join(
        f"| {n} | {pm(n, 'raw_te')} | {pm(n, 'raw_re')} | {pm(n, 'ransac_te')} | {pm(n, 'ransac_re')} | "
        f"{metrics[f'align/{n}/match_seconds']:.4f} | {metrics[f'align/{n}/raw_failures']} / "
        f"{metrics[f'align/{n}/ransac_failures']} |" for n in errors)
    objects = "\n".join(
        f"| {k} | {o.sequence} | {o.frames[0]}, {o.frames[1]} | {o.object.id} | {o.object.label} | {len(o.object.a)} "
        f"| {r.keypoints[0]} | {e[0]:.2f} | {e[1]:.3f} | {e[2]:.2f} | {e[3]:.3f} |"
        for k, (o, r, e) in enumerate(zip(seen, best_rows, errors[best])))
    names = {"ids": f"simulator instances ({', '.join(params.classes)})",
             "clusters": "DBSCAN clusters off the ground plane, static by the ground-truth motion"}
    source = " and ".join(names[s] for s in sorted(sources))
    return (f"# Object alignment: {len(seen)} static objects of {data}, scans t and t+{cfg.gap}\n\n"
            f"| method | raw t_e (m) | raw r_e (rad) | RANSAC t_e (m) | RANSAC r_e (rad) | match t (s) | "
            f"failed raw / RANSAC |\n|---|---|---|---|---|---|---|\n{table}\n\n"
            f"Raw: least squares over all correspondences (each keypoint of the object in scan t with its best "
            f"match among its keypoints in scan t+{cfg.gap}); RANSAC: Open3D correspondence RANSAC "
            f"({ransac_params.describe()}), then least squares over its inliers. t_e, r_e: errors of the motion "
            f"from scan t's sensor frame into scan t+{cfg.gap}'s, mean ± std over the objects where one was "
            f"found. Objects: {source}, {params.min_points}-{params.max_points} points in both scans; "
            f"keypoints: uniform sampling, leaf {cfg.keypoint_radius} m; handcrafted radius {cfg.radius} m; "
            f"match t: seconds per object.\n{note}\n"
            f"## Each object, {best} (lowest mean raw t_e)\n\n"
            f"| # | sequence | frames | id | class | points | keypoints | raw t_e (m) | raw r_e (rad) | "
            f"RANSAC t_e (m) | RANSAC r_e (rad) |\n|---|---|---|---|---|---|---|---|---|---|---|\n{objects}\n\n"
            + "".join(f"![object {k}]({name})\n" for k, name in enumerate(figures)))


if __name__ == "__main__":
    main()
