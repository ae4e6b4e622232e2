"""Describing the observations of an evaluation split with any `Descriptor`, straight from the scans:
each frame is loaded once, and every descriptor describes the observations seen in it at their scan
points (the very points the cached patches are centred on)."""
from __future__ import annotations

import time

import numpy as np
from tqdm import tqdm

from datamodules.cache import load_arrays
from datamodules.datamodule import PatchPairDataModule
from zoo.api import Descriptor
from zoo.handcrafted.neighbourhoods import point_indices


def describe_observations(descriptors: dict[str, Descriptor], dm: PatchPairDataModule, observations: np.ndarray,
                          split: str = "test") -> tuple[dict[str, np.ndarray], dict[str, float]]:
    """(len(observations), size) descriptors per name, and seconds per keypoint per name."""
    out = {name: np.zeros((len(observations), d.size), np.float32) for name, d in descriptors.items()}
    seconds = dict.fromkeys(descriptors, 0.0)
    store = dm.store(split)
    part = np.searchsorted(store.offsets, observations, side="right") - 1
    sequences = dm.build(split)
    for p in np.unique(part):
        sel = np.flatnonzero(part == p)
        arrays, _ = load_arrays(store.parts[p])  # the validated part the patches come from
        rows = observations[sel] - store.offsets[p]
        frames, world = arrays["frame"][rows], arrays["world"][rows].astype(np.float64)
        for f in tqdm(np.unique(frames), desc=f"describe {sequences[p].name}", unit="frame", leave=False):
            here = sel[frames == f]
            scan = sequences[p][int(f)]
            inv = np.linalg.inv(scan.pose)
            sensor_frame = world[frames == f] @ inv[:3, :3].T + inv[:3, 3]
            keys = scan.points[point_indices(scan.points, sensor_frame)].astype(np.float64)
            for name, d in descriptors.items():
                start = time.perf_counter()
                out[name][here] = d.describe(scan, keys).descriptors
                seconds[name] += time.perf_counter() - start
    return out, {name: s / max(1, len(observations)) for name, s in seconds.items()}


def pair_scores(descriptors: dict[str, Descriptor], dm: PatchPairDataModule, pairs: np.ndarray,
                split: str = "test") -> tuple[dict[str, np.ndarray], dict[str, float]]:
    """Scores of `pairs` (observation indices of `split`) per descriptor, and seconds per keypoint."""
    unique, inverse = np.unique(pairs, return_inverse=True)
    inverse = inverse.reshape(pairs.shape)
    described, seconds = describe_observations(descriptors, dm, unique, split)
    return {name: d.score(described[name][inverse[:, 0]], described[name][inverse[:, 1]])
            for name, d in descriptors.items()}, seconds
