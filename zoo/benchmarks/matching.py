"""`Descriptor.match` of two whole scans: candidate matching (`zoo.descriptors.matching`) of N x M keypoints
at several candidate counts, against the exact all-pairs metric on the first `exact_size` keypoints of each
side (the same run; all pairs of the whole scans take minutes) — its seconds there and the share of its mutual
matches the candidates recover — and a Euclidean (hinge) model's exact matching of the whole scans beside."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from datamodules.keypoints import uniform_sample
from datamodules.scans.io import read_frame
from datamodules.scans.synthetic.sequence import SyntheticSequence
from zoo.benchmarks.timing import timed
from zoo.descriptors.base import Descriptor, Features


def _scans(cfg: DictConfig) -> tuple[list[tuple[np.ndarray, np.ndarray]], str]:
    if len(cfg.scans) == 2 and all(Path(p).is_file() for p in cfg.scans):
        return [read_frame(Path(p)) for p in cfg.scans], "real " + " and ".join(f"`{Path(p).name}`" for p in cfg.scans)
    seq = SyntheticSequence("hdl64e", seed=0, frames=4)
    return [(seq[i].points, seq[i].intensity) for i in (0, 3)], "simulated HDL-64E frames 0 and 3"


def _subset(f: Features, n: int) -> Features:
    return Features(f.keypoints[:n], f.descriptors[:n], f.method, f.patch)


def _pairs(m) -> set[tuple[int, int]]:
    return set(zip(m.a.tolist(), m.b.tolist()))


def run(cfg: DictConfig, data: DictConfig) -> tuple[dict[str, float], str]:
    scans, what = _scans(cfg)
    rng = np.random.default_rng(0)
    keys = []
    for points, _ in scans:
        k = points[uniform_sample(points, cfg.keypoint_radius)].astype(np.float64)
        keys.append(k[rng.permutation(len(k))[: cfg.keypoints]])
    metrics, rows = {}, []
    d = Descriptor.load(cfg.ckpt)
    fa, fb = (d.describe(scan, k) for scan, k in zip(scans, keys))
    n, m = len(fa), len(fb)
    sa, sb = _subset(fa, cfg.exact_size), _subset(fb, cfg.exact_size)
    exact_s, exact = timed(lambda: d.match(sa, sb, exact=True))
    rows.append(f"| {d.name}, exact all pairs | {len(sa)} x {len(sb)} | {exact_s:.2f} | {len(exact)} | 100.0 |")
    metrics |= {"matching/exact_subset_s": exact_s, "matching/exact_subset_matches": len(exact)}
    for k in cfg.candidates:
        d.candidates = k
        sub = d.match(sa, sb, exact=False)
        recovered = len(_pairs(sub) & _pairs(exact)) / max(len(exact), 1)
        whole_s, whole = timed(lambda: d.match(fa, fb, exact=False), cfg.repeats)
        rows.append(f"| {d.name}, {k} candidates | {n} x {m} | {whole_s:.2f} | {len(whole)} | {100 * recovered:.1f} |")
        metrics |= {f"matching/candidates{k}/s": whole_s, f"matching/candidates{k}/matches": len(whole),
                    f"matching/candidates{k}/recovered": recovered}
    if cfg.euclidean:
        e = Descriptor.load(cfg.euclidean)
        ea, eb = (e.describe(scan, k) for scan, k in zip(scans, keys))
        e_s, e_m = timed(lambda: e.match(ea, eb), cfg.repeats)
        rows.append(f"| {e.name} (`{cfg.euclidean}`), exact Euclidean | {len(ea)} x {len(eb)} | {e_s:.2f} | "
                    f"{len(e_m)} | |")
        metrics["matching/euclidean_s"] = e_s
    report = (f"## Matching two whole scans ({what}; `{cfg.ckpt}`, precision {d.precision})\n\n"
              "| matcher | keypoints | seconds | mutual matches | exact matches recovered (%) |\n"
              "|---|---|---|---|---|\n"
              + "\n".join(rows) + f"\n\nRecovered: of the exact matcher's mutual matches among the first {len(sa)} "
              f"keypoints of each scan, the share the candidate matcher finds on the same keypoints.\n")
    return metrics, report
