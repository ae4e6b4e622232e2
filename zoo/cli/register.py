"""`python -m zoo.register ckpts=[...] handcrafted=[fpfh] data=...`: whole-scan registration, every method
on the same scan pairs and keypoints (see `zoo.evaluation.registration`).

Pairs: in each test sequence of the data config (a folder: all its frames), each frame with the first
later frame at least `registration.min_distance` away; scan b of a pair is matched onto scan a. With
`yaw=true`, scan b is first turned by a random yaw about its sensor's z axis (seeded by `seed`), as a
sensor mounted at another heading would have seen it. Writes
`metrics.json` (`register/<method>/recall`, `rte_cm`, `rre_deg` over the registered pairs,
`seconds_per_pair`, and per pair on average `matches`, `true_matches`, `inliers`), `report.md` and
`results.csv` (a row per method and pair).
"""
from __future__ import annotations

import csv
from pathlib import Path

import hydra
import numpy as np
from omegaconf import DictConfig
from tqdm import tqdm

from datamodules.configs import CONFIG_DIR
from datamodules.errors import DataError
from datamodules.keypoints import KeypointParams, sample_keypoints
from datamodules.params import config_params
from zoo.cli.app import clean_errors, write_outputs
from zoo.evaluation.data import evaluation_data
from zoo.evaluation.methods import checkpoint_note, descriptors
from zoo.evaluation.registration import PairResult, distant_pairs, register_pair, turned
from zoo.registration.motion import RansacParams
from zoo.registration.pair import RegistrationParams


@hydra.main(config_path=str(CONFIG_DIR), config_name="register", version_base="1.3")
@clean_errors
def main(cfg: DictConfig) -> None:
    dm = evaluation_data(cfg.data)
    params = config_params(RegistrationParams, cfg.registration, "registration")
    ransac_params = config_params(RansacParams, cfg.ransac, "ransac")
    compared, files = descriptors(cfg.ckpts, cfg.handcrafted, cfg.radius)
    key_params = KeypointParams(radius=cfg.keypoint_radius, min_points=dm.keypoints.min_points,
                                min_height=cfg.min_height)
    pairs = [(seq, i, j) for seq in dm.build("test") for i, j in distant_pairs(seq.poses, params.min_distance)]
    pairs = pairs[: cfg.max_pairs] if cfg.max_pairs else pairs
    if not pairs:
        raise DataError(f"registration.min_distance={params.min_distance}: no two frames of the test sequences "
                        "are that far apart; use longer sequences (data.source.frames=) or a smaller distance")
    results: dict[str, list[PairResult]] = {name: [] for name in compared}
    rng = np.random.default_rng(cfg.seed)
    for seq, i, j in tqdm(pairs, desc="register", unit="pair"):
        a, b = seq[i], seq[j]
        if cfg.yaw:
            b = turned(b, rng.uniform(-np.pi, np.pi))
        keys = tuple(sample_keypoints(s.points, s.intensity, dm.patch, key_params) for s in (a, b))
        truth = np.linalg.inv(a.pose) @ b.pose  # b's sensor frame -> a's
        for name, d in compared.items():
            results[name].append(register_pair(d, a, b, keys, truth, ransac_params, params))
    run_dir = Path(cfg.paths.output_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    metrics, rows = {"register/pairs": len(pairs)}, []
    for name, res in results.items():
        ok = np.array([r.success(params) for r in res])
        rte, rre = np.array([r.rte for r in res]), np.array([r.rre for r in res])
        summary = {"recall": float(ok.mean()), "rte_cm": float(100 * rte[ok].mean()) if ok.any() else float("nan"),
                   "rre_deg": float(rre[ok].mean()) if ok.any() else float("nan"),
                   "seconds_per_pair": float(np.mean([r.seconds for r in res])),
                   "matches": float(np.mean([r.matches for r in res])),
                   "true_matches": float(np.mean([r.true_matches for r in res])),
                   "inliers": float(np.mean([r.inliers for r in res]))}
        metrics |= {f"register/{name}/{k}": v for k, v in summary.items()}
        rows.append((name, summary))
    with open(run_dir / "results.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["method", "sequence", "frame_a", "frame_b", "rte_m", "rre_deg", "success", "matches",
                         "true_matches", "inliers", "seconds", "turn"])
        for name, res in results.items():
            for (seq, i, j), r in zip(pairs, res):
                writer.writerow([name, seq.name, i, j, f"{r.rte:.4f}", f"{r.rre:.4f}", int(r.success(params)),
                                 r.matches, r.true_matches, r.inliers, f"{r.seconds:.3f}", r.turn])
    table = "\n".join(f"| {n} | {100 * s['recall']:.1f} | {s['rte_cm']:.1f} | {s['rre_deg']:.2f} | "
                      f"{s['matches']:.1f} | {s['true_matches']:.1f} | {s['inliers']:.1f} | "
                      f"{s['seconds_per_pair']:.2f} |" for n, s in rows)
    matching = "mutual" if params.mutual else "one-way"
    matching += " best match" if params.top_k == 1 else f" top-{params.top_k} matches"
    report = (f"# Registration of {len(pairs)} scan pairs of {dm.name} at least {params.min_distance:g} m apart\n\n"
              f"| method | recall (%) | RTE (cm) | RRE (deg) | matches | true matches | RANSAC inliers | s / pair |\n"
              f"|---|---|---|---|---|---|---|---|\n{table}\n\n"
              f"Success: RTE < {params.max_rte:g} m and RRE < {params.max_rre:g} deg; RTE and RRE are means over the "
              f"registered pairs. Keypoints: uniform sampling (leaf {cfg.keypoint_radius} m, at least "
              f"{key_params.min_points} points in the {dm.patch.cube_size} m cube), the same for every method; "
              f"{matching} of each keypoint of scan b among scan a's; "
              f"true matches: matches that the true motion brings within the RANSAC threshold of each other. "
              f"Open3D correspondence RANSAC ({ransac_params.describe()})"
              + (f", then point-to-plane ICP ({params.icp_voxel} m voxels)" if params.icp else "")
              + f"; handcrafted radius {cfg.radius} m. Time per pair: describing both scans, matching, RANSAC"
              + (" and ICP" if params.icp else "") + ".\n" + checkpoint_note(files))
    write_outputs(run_dir, metrics, report)


if __name__ == "__main__":
    main()
