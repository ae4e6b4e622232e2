"""Figures people would rather look at than read: patch pairs (both channels) and ROC curves."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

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
