"""The paper's computation-time tables on one real HDL-64E scan, every method through the `Descriptor` API:

- Table IV: ms per feature against the neighbourhood radius (the cube edge) at one sampling radius,
  learned as patch + network, handcrafted per keypoint with normal estimation included (and shown apart);
- Table V: seconds per scan against the sampling radius at one neighbourhood radius, split the same way,
  with the keypoint count of each column;
- matching: seconds of `Descriptor.match` (mutual best match) of two scans' keypoints at the Table IV
  sampling, and of N x N keypoints.

A cell whose work pilots on the first keypoints predict to exceed the time cap is extrapolated from the
pilots and marked `*`. Learned methods are the trained checkpoints given, else untrained backbone x
head models (speed does not depend on the weights).
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from datamodules.errors import DataError
from datamodules.keypoints import uniform_sample
from datamodules.patches import PatchExtractor
from zoo.benchmarks.api import untrained
from zoo.benchmarks.patches import _scan
from zoo.benchmarks.timing import timed
from zoo.descriptors.base import Descriptor, Features
from zoo.descriptors.learned import LearnedDescriptor
from zoo.handcrafted.neighbourhoods import normals
from zoo.plots import timing_figure


@dataclass(frozen=True)
class Cell:
    """Seconds of one table cell, and whether they are extrapolated from a pilot."""

    seconds: float
    extrapolated: bool = False

    def __add__(self, other: Cell) -> Cell:
        return Cell(self.seconds + other.seconds, self.extrapolated or other.extrapolated)

    def text(self, scale: float = 1.0, digits: int = 3) -> str:
        return f"{self.seconds * scale:.{digits}f}{'*' if self.extrapolated else ''}"


class Timer:
    """Times work on the first n of a set of keypoints; past the cap, a line through pilots of p and 2p
    keypoints (which keeps fixed costs, such as building a search tree, out of the slope)."""

    def __init__(self, cap_s: float, pilot: int):
        self.cap_s, self.pilot = cap_s, pilot

    def __call__(self, run: Callable[[int], object], n: int) -> Cell:
        """Seconds of `run(n)`, measured (best of 3 where a run takes under a second), or extrapolated
        where the pilots predict more than the cap."""
        p = self.pilot
        if n > 2 * p:
            small, large = timed(lambda: run(p))[0], timed(lambda: run(2 * p))[0]
            predicted = large + max(large - small, 0.0) * (n - 2 * p) / p
            if predicted > self.cap_s:
                return Cell(predicted, True)
        best = timed(lambda: run(n))[0]
        for _ in range(2 if best < 1.0 else 0):
            best = min(best, timed(lambda: run(n))[0])
        return Cell(best)


class Methods:
    """The compared descriptors and their cells: learned = patches + network, handcrafted = descriptor
    (its normals included)."""

    def __init__(self, cfg: DictConfig, points: np.ndarray, intensity: np.ndarray):
        self.points, self.intensity, self.timer = points, intensity, Timer(cfg.cap_s, cfg.pilot)
        self.learned: dict[str, LearnedDescriptor] = {}
        for ckpt in cfg.ckpts:
            d = Descriptor.load(ckpt, compile=cfg.compile)
            self.learned[d.name] = d
        if not cfg.ckpts:
            for backbone in cfg.backbones:
                for head in cfg.heads:
                    d = untrained(backbone, head, compile=cfg.compile)
                    self.learned[d.name] = d
        self.handcrafted = list(cfg.handcrafted)
        self.normals_s = timed(lambda: normals(points))[0]
        for name in self.handcrafted:  # compile the descriptors' kernels before timing them
            Descriptor.handcrafted(name, radius=0.5).describe((points[:3000], intensity[:3000]), points[:4])
        for d in self.learned.values():
            d.describe((points, intensity), points[:d.batch].astype(np.float64))

    @property
    def names(self) -> list[str]:
        return [*self.learned, *(n.upper() for n in self.handcrafted)]

    def patches(self, d: LearnedDescriptor, keys: np.ndarray, cube: float) -> tuple[Cell, np.ndarray]:
        params = replace(d.patch, cube_size=cube)
        s, codes = timed(lambda: PatchExtractor(self.points, self.intensity, params).patches(keys)[0])
        return Cell(s), codes

    def network(self, d: LearnedDescriptor, codes: np.ndarray) -> Cell:
        return self.timer(lambda k: d.embed_codes(codes[:k]), len(codes))

    def handcrafted_cell(self, name: str, keys: np.ndarray, radius: float) -> Cell:
        d = Descriptor.handcrafted(name, radius=radius)
        return self.timer(lambda k: d.describe((self.points, self.intensity), keys[:k]), len(keys))

    def matching(self, keys_a: np.ndarray, keys_b: np.ndarray) -> dict[str, Cell]:
        """Seconds of matching random descriptors of each method's size at these keypoints (match time
        depends on the counts and the descriptor size only)."""
        rng = np.random.default_rng(0)
        out = {}
        for d in [*self.learned.values(), *(Descriptor.handcrafted(n) for n in self.handcrafted)]:
            fa, fb = (Features(k, rng.standard_normal((len(k), d.size)).astype(np.float32), d.identity)
                      for k in (keys_a, keys_b))
            out[d.name] = self.timer(lambda k: d.match(Features(fa.keypoints[:k], fa.descriptors[:k], d.identity), fb,
                                                       exact=True), len(fa))
        return out


def sample(points: np.ndarray, radius: float) -> tuple[np.ndarray, float]:
    """Uniformly sampled keypoints (K, 3) and the seconds sampling took."""
    s, keys = timed(lambda: points[uniform_sample(points, radius)].astype(np.float64))
    return keys, s


def table_iv(m: Methods, cfg: DictConfig, keys: np.ndarray) -> tuple[dict[str, dict[float, Cell]], str]:
    """Per-feature cells (seconds) per method and radius at `keys`, and the markdown table."""
    k = len(keys)
    cells: dict[str, dict[float, Cell]] = {}
    lines = []
    for name, d in m.learned.items():
        parts = [m.patches(d, keys, r) for r in cfg.radii]
        net = m.network(d, parts[-1][1])
        cells[name] = {r: patch + net for r, (patch, _) in zip(cfg.radii, parts)}
        lines.append(f"| {name} | " + " | ".join(f"{patch.text(1e3 / k)} + {net.text(1e3 / k)} = "
                                                 f"{(patch + net).text(1e3 / k)}" for patch, _ in parts) + " |")
    for name in m.handcrafted:
        cells[name.upper()] = {r: m.handcrafted_cell(name, keys, r) for r in cfg.radii}
        lines.append(f"| {name.upper()} | " + " | ".join(c.text(1e3 / k) for c in cells[name.upper()].values()) + " |")
    if m.handcrafted:
        lines.append("| of which normals (all handcrafted) | "
                     + " | ".join(f"{1e3 * m.normals_s / k:.3f}" for _ in cfg.radii) + " |")
    header = ("| method | " + " | ".join(f"{r} m" for r in cfg.radii) + " |\n|---|" + "---|" * len(cfg.radii))
    text = (f"### Table IV: ms per feature against the neighbourhood radius (sampling {cfg.sampling} m, {k:,} "
            "keypoints; learned: patch + network = total)\n\n" + header + "\n" + "\n".join(lines) + "\n")
    return cells, text


def table_v(m: Methods, cfg: DictConfig) -> tuple[dict[str, dict[float, Cell]], str, dict[float, tuple[int, float]]]:
    """Per-scan cells (seconds) per method and sampling radius, the markdown table, and per sampling radius
    the keypoint count and the seconds sampling took."""
    cells: dict[str, dict[float, Cell]] = {name: {} for name in m.names}
    rows: dict[str, list[str]] = {name: [] for name in ["keypoint sampling", *m.names]}
    counts = {}
    for s in cfg.samplings:
        keys, sampling_s = sample(m.points, s)
        counts[s] = len(keys), sampling_s
        rows["keypoint sampling"].append(f"{sampling_s:.3f}")
        for name, d in m.learned.items():
            patch, codes = m.patches(d, keys, cfg.radius)
            net = m.network(d, codes)
            cells[name][s] = patch + net
            rows[name].append(f"{patch.text()} + {net.text()} = {(patch + net).text()}")
        for name in m.handcrafted:
            cells[name.upper()][s] = cell = m.handcrafted_cell(name, keys, cfg.radius)
            rows[name.upper()].append(cell.text())
    if m.handcrafted:
        rows["of which normals (all handcrafted)"] = [f"{m.normals_s:.3f}"] * len(cfg.samplings)
    header = ("| method | " + " | ".join(f"{s} m ({counts[s][0]:,})" for s in cfg.samplings) + " |\n|---|"
              + "---|" * len(cfg.samplings))
    text = (f"### Table V: seconds per scan against the sampling radius (keypoints in brackets; neighbourhood "
            f"radius {cfg.radius} m; learned: patches + network = total)\n\n" + header + "\n"
            + "\n".join(f"| {name} | " + " | ".join(r) + " |" for name, r in rows.items()) + "\n")
    return cells, text, counts


def run(cfg: DictConfig, data: DictConfig) -> tuple[dict[str, float], str]:
    if cfg.pilot < 1 or not cfg.cap_s > 0:
        raise DataError(f"tables.pilot={cfg.pilot}, tables.cap_s={cfg.cap_s}: need pilot >= 1 keypoint and cap_s > 0 s")
    points, intensity, what = _scan(cfg)
    m = Methods(cfg, points, intensity)
    keys, _ = sample(points, cfg.sampling)
    k = len(keys)
    iv, iv_text = table_iv(m, cfg, keys)
    v, v_text, counts = table_v(m, cfg)
    rng = np.random.default_rng(0)
    n = min(cfg.match_size, len(keys))
    small = keys[rng.choice(len(keys), n, replace=False)]
    scans, square = m.matching(keys, keys[::-1]), m.matching(small, small[::-1])
    metrics = {}
    for name in m.names:
        metrics |= {f"tables/iv/{name}/r{r}/ms_per_feature": 1e3 * c.seconds / k for r, c in iv[name].items()}
        metrics |= {f"tables/v/{name}/s{s}/seconds": c.seconds for s, c in v[name].items()}
        metrics |= {f"tables/match/{name}/scan_s": scans[name].seconds,
                    f"tables/match/{name}/square_s": square[name].seconds}
    metrics |= {f"tables/v/keypoints/s{s}": c for s, (c, _) in counts.items()}
    whole = ""
    if cfg.sampling in counts:
        count, sampling_s = counts[cfg.sampling]
        totals = {name: Cell(sampling_s) + v[name][cfg.sampling] for name in m.names}
        metrics |= {f"tables/whole_scan/{name}_s": t.seconds for name, t in totals.items()}
        whole = (f"Whole scan, sampling {cfg.sampling} m, {count:,} keypoints, radius {cfg.radius} m, keypoint "
                 "sampling included (learned: keypoints + patches + descriptors; handcrafted: keypoints + normals + "
                 "descriptors): " + ", ".join(f"{name} {t.text(digits=2)} s" for name, t in totals.items()) + ".\n\n")
    match_text = (f"### Matching: seconds of `Descriptor.match` (mutual best match)\n\n| method | {k:,} x {k:,} "
                  f"(sampling {cfg.sampling} m) | {n:,} x {n:,} |\n|---|---|---|\n"
                  + "\n".join(f"| {name} | {scans[name].text()} | {square[name].text()} |" for name in m.names) + "\n")
    out = Path(cfg.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figure = timing_figure({name: {r: c.seconds / k for r, c in iv[name].items()} for name in m.names},
                           {name: {counts[s][0]: c.seconds for s, c in v[name].items()} for name in m.names})
    figure.savefig(out / "tables.png", dpi=110)
    d = next(iter(m.learned.values()), None)
    setting = (f"network batch {d.batch}, precision {d.precision}, {'compiled' if cfg.compile else 'not compiled'}"
               if d else "no learned method")
    report = (f"## Computation time ({what}, {len(points):,} points; {setting}; `*`: extrapolated from the first "
              f"{cfg.pilot} and {2 * cfg.pilot} keypoints past the {cfg.cap_s:g} s cap)\n\n"
              + "\n".join([iv_text, v_text, whole + match_text])
              + "\nMatching uses random descriptors of each method's size (its time depends on the counts and the "
              "size only).\n\n![timing](tables.png)\n")
    return metrics, report
