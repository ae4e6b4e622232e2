"""Figures people would rather look at than read: patch pairs (both channels), ROC curves, object
alignments before and after, two scans registered (from above, and their correspondences), computation time."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Line3DCollection  # noqa: E402

from datamodules.patches import CHANNELS  # noqa: E402


def patch_pairs_figure(a: np.ndarray, b: np.ndarray, labels: np.ndarray, scores: np.ndarray | None = None,
                       channels: tuple[str, ...] = CHANNELS) -> plt.Figure:
    """One row per pair: each channel of patch a, then of patch b; empty voxels (below 0) drawn white."""
    n, c = len(a), a.shape[1]
    fig, axes = plt.subplots(n, 2 * c, figsize=(1.6 * 2 * c, 1.7 * n), squeeze=False)
    cmap = plt.get_cmap("viridis").with_extremes(under="white")
    for i in range(n):
        for j, patch in enumerate((a[i], b[i])):
            for k in range(c):
                ax = axes[i, j * c + k]
                ax.imshow(patch[k], cmap=cmap, vmin=0.0, vmax=1.0)
                ax.set_xticks([]), ax.set_yticks([])
                if i == 0:
                    ax.set_title(f"{'ab'[j]}: {channels[k]}", fontsize=8)
        text = "match" if labels[i] else "non-match"
        if scores is not None:
            text += f"\nscore {scores[i]:.3f}"
        axes[i, 0].set_ylabel(text, fontsize=8)
    fig.tight_layout()
    return fig


def roc_figure(curves: dict[str, tuple[np.ndarray, np.ndarray]], fpr95: dict[str, float] | None = None) -> plt.Figure:
    """ROC curves (false-positive rate on a log axis) of several methods."""
    fig, ax = plt.subplots(figsize=(5.5, 4.5))
    for name, (fpr, tpr) in curves.items():
        label = name if not fpr95 else f"{name} (FPR95 {100 * fpr95[name]:.2f}%)"
        ax.plot(np.maximum(fpr, 1e-5), tpr, label=label)
    ax.axhline(0.95, color="grey", lw=0.5, ls="--")
    ax.set_xscale("log")
    ax.set_xlim(1e-4, 1.0)
    ax.set_xlabel("false-positive rate")
    ax.set_ylabel("true-positive rate")
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    return fig


def realism_figure(histograms: dict[str, dict[str, np.ndarray]], bins: dict[str, np.ndarray]) -> plt.Figure:
    """Normalised histograms of each statistic over `bins` (one panel each) and the share of points per
    ring (`ring_points`), one line per set of scans."""
    fig, axes = plt.subplots(1, len(bins) + 1, figsize=(4 * (len(bins) + 1), 3.4))
    for ax, (stat, edges) in zip(axes, bins.items()):
        for name, h in histograms.items():
            ax.stairs(h[stat], edges, label=name)
        ax.set_xlabel(stat.replace("_", " "))
        if stat == "cube_points":
            ax.set_xscale("log")
    for name, h in histograms.items():
        axes[-1].plot(h["ring_points"], label=name)
    axes[-1].set_xlabel("ring (top to bottom)")
    axes[0].set_ylabel("share")
    axes[-1].legend(fontsize=7)
    fig.tight_layout()
    return fig


def alignment_figure(a: np.ndarray, b: np.ndarray, aligned: np.ndarray | None, src: np.ndarray, dst: np.ndarray,
                     inliers: np.ndarray, title: str = "", max_lines: int = 150) -> plt.Figure:
    """An object of scans a and b (sensor frames): before, as seen, with correspondences `src` -> `dst`
    (green: inlier, red: outlier; at most `max_lines` drawn); after, a's points `aligned` onto b
    (None: no motion was found)."""
    fig = plt.figure(figsize=(11, 5))
    both = np.concatenate([a, b])
    centre, half = both.mean(0), (both.max(0) - both.min(0)).max() / 2 + 0.2
    shown = np.linspace(0, len(src) - 1, min(len(src), max_lines)).round().astype(int)
    for k, (points, name) in enumerate(((a, "before"), (aligned, "after"))):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        if points is None:
            ax.text2D(0.5, 0.5, "no motion found", transform=ax.transAxes, ha="center")
        else:
            ax.scatter(*points.T, s=2, c="tab:blue", label="scan t")
        ax.scatter(*b.T, s=2, c="tab:orange", label="scan t+gap")
        if k == 0 and len(shown):
            colours = np.where(inliers[shown, None], [[0.1, 0.7, 0.1, 0.8]], [[0.85, 0.1, 0.1, 0.5]])
            ax.add_collection3d(Line3DCollection(np.stack([src[shown], dst[shown]], 1), colors=colours, lw=0.6))
        for axis, c in zip("xyz", centre):
            getattr(ax, f"set_{axis}lim")(c - half, c + half)
        ax.set_box_aspect((1, 1, 1))
        ax.set_title(name, fontsize=9)
        ax.tick_params(labelsize=6)
        ax.legend(fontsize=7, loc="upper left", markerscale=4)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def timing_figure(per_feature: dict[str, dict[float, float]], per_scan: dict[str, dict[int, float]]) -> plt.Figure:
    """Computation time, one line per method: ms per feature (given in seconds) against the neighbourhood
    radius (the paper's Table IV) and seconds per scan against the keypoint count (Table V), log axes."""
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.5))
    for name in per_feature:
        left.plot(list(per_feature[name]), [1e3 * s for s in per_feature[name].values()], marker="o", label=name)
        right.plot(list(per_scan[name]), list(per_scan[name].values()), marker="o", label=name)
    left.set(xscale="log", yscale="log", xlabel="neighbourhood radius (m)", ylabel="ms per feature")
    right.set(xscale="log", yscale="log", xlabel="keypoints per scan", ylabel="seconds per scan")
    for ax in (left, right):
        ax.grid(True, which="both", alpha=0.3)
    right.legend(fontsize=7)
    fig.tight_layout()
    return fig


def _near(points: np.ndarray, reach: float) -> np.ndarray:
    """The points within `reach` of the sensor horizontally (a street scene reaches far along the road)."""
    return points[np.abs(points[:, :2]).max(1) <= reach]


def _topdown(ax, points: np.ndarray, colour: str, label: str, shown: int = 30000) -> None:
    pick = np.linspace(0, len(points) - 1, min(len(points), shown)).round().astype(int)
    ax.scatter(points[pick, 0], points[pick, 1], s=0.3, c=colour, label=label, linewidths=0)


def scan_pair_figure(a: np.ndarray, b: np.ndarray, b_in_a: np.ndarray | None, title: str = "",
                     reach: float = 40.0) -> plt.Figure:
    """Two scans seen from above, within `reach` (m) of a's sensor: before, each in its own sensor frame;
    after, b's points `b_in_a` moved into a's frame (None: no motion was found)."""
    fig, axes = plt.subplots(1, 2, figsize=(13, 6.5), sharex=True, sharey=True)
    for ax, (points, name) in zip(axes, ((b, "before"), (b_in_a, "after"))):
        _topdown(ax, _near(a, reach), "tab:blue", "scan a")
        if points is None:
            ax.text(0.5, 0.5, "no motion found", transform=ax.transAxes, ha="center")
        else:
            _topdown(ax, _near(points, reach), "tab:orange", "scan b")
        ax.set(title=name, aspect="equal", xlabel="x (m)", xlim=(-reach, reach), ylim=(-reach, reach))
        ax.legend(fontsize=7, loc="upper left", markerscale=20)
    axes[0].set_ylabel("y (m)")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def matches_figure(a: np.ndarray, b: np.ndarray, target: np.ndarray, source: np.ndarray, inliers: np.ndarray,
                   title: str = "", reach: float = 40.0, max_lines: int = 300) -> plt.Figure:
    """Correspondences seen from above, within `reach` (m) of each sensor: scan a (left) and scan b (right,
    shifted beside it), each match joining a keypoint `source` of b to its `target` of a (green: RANSAC
    inlier, red: outlier; at most `max_lines` of each)."""
    shift = np.array([2 * reach + 5.0, 0.0, 0.0])
    fig, ax = plt.subplots(figsize=(14, 6.5))
    _topdown(ax, _near(a, reach), "0.6", "scan a")
    _topdown(ax, _near(b, reach) + shift, "0.8", "scan b (shifted)")
    for mask, colour, name in ((~inliers, (0.85, 0.1, 0.1, 0.35), "outliers"), (inliers, (0.1, 0.65, 0.1, 0.8),
                                                                               "inliers")):
        rows = np.flatnonzero(mask)
        rows = rows[np.linspace(0, len(rows) - 1, min(len(rows), max_lines)).round().astype(int)] if len(rows) else rows
        segments = np.stack([target[rows, :2], source[rows, :2] + shift[:2]], 1)
        ax.add_collection(LineCollection(segments, colors=[colour], lw=0.6, label=f"{name} ({mask.sum()})"))
    ax.set(aspect="equal", xlabel="x (m)", ylabel="y (m)", title=title, xlim=(-reach, 3 * reach + 5.0),
           ylim=(-reach, reach))
    ax.legend(fontsize=7, loc="upper left", markerscale=20)
    fig.tight_layout()
    return fig
