"""Scoring the fixed evaluation pairs with any descriptor: a trained checkpoint or a handcrafted method.

Each observation taking part in a pair is described once; pairs are then scored from the descriptors
(the learned head's `score`, or minus the Euclidean distance for handcrafted descriptors).
"""
from __future__ import annotations

import time

import numpy as np
import torch
from tqdm import tqdm

from datamodules.cache import load_arrays
from datamodules.datamodule import PatchPairDataModule
from datamodules.patches import CHANNELS
from zoo.handcrafted import DESCRIPTORS
from zoo.handcrafted.neighbourhoods import point_indices
from zoo.module import DescriptorModule


def learned_scores(module: DescriptorModule, dm: PatchPairDataModule, pairs: np.ndarray, split: str = "test",
                   batch: int = 512) -> np.ndarray:
    """Scores of `pairs` (observation indices of `split`) under a trained module."""
    store = dm.store(split, tuple(module.hparams.channels or CHANNELS))
    unique, inverse = np.unique(pairs, return_inverse=True)
    with torch.no_grad():
        desc = torch.cat([module.embed(store[chunk]) for chunk in
                          tqdm(np.array_split(unique, max(1, len(unique) // batch)), desc="describe", unit="batch")])
        inverse = torch.from_numpy(inverse.reshape(pairs.shape))
        scores = [module.head.score(desc[i[:, 0]], desc[i[:, 1]]).float() for i in inverse.split(4096)]
    return torch.cat(scores).numpy()


def handcrafted_descriptors(method: str, dm: PatchPairDataModule, observations: np.ndarray, radius: float,
                            split: str = "test") -> np.ndarray:
    """(len(observations), size) descriptors of `method` at the observations' points, from the raw scans."""
    describe, size = DESCRIPTORS[method]
    out = np.zeros((len(observations), size), np.float32)
    store = dm.store(split)
    part = np.searchsorted(store.offsets, observations, side="right") - 1
    sequences = dm.build(split)
    for p in np.unique(part):
        sel = np.flatnonzero(part == p)
        arrays, _ = load_arrays(store.files[p].parent)  # the validated part the patches come from
        rows = observations[sel] - store.offsets[p]
        frames, world = arrays["frame"][rows], arrays["world"][rows].astype(np.float64)
        for f in tqdm(np.unique(frames), desc=f"{method} {sequences[p].name}", unit="frame", leave=False):
            here = sel[frames == f]
            scan = sequences[p][int(f)]
            inv = np.linalg.inv(scan.pose)
            sensor_frame = world[frames == f] @ inv[:3, :3].T + inv[:3, 3]
            keys = scan.points[point_indices(scan.points, sensor_frame)].astype(np.float64)
            out[here] = describe(scan.points, keys, radius)
    return out


def handcrafted_scores(method: str, dm: PatchPairDataModule, pairs: np.ndarray, radius: float,
                       split: str = "test") -> tuple[np.ndarray, float]:
    """Minus the Euclidean distance of `method`'s descriptors for `pairs`, and seconds per keypoint."""
    unique, inverse = np.unique(pairs, return_inverse=True)
    start = time.perf_counter()
    desc = handcrafted_descriptors(method, dm, unique, radius, split)
    seconds = (time.perf_counter() - start) / max(1, len(unique))
    inverse = inverse.reshape(pairs.shape)
    return -np.linalg.norm(desc[inverse[:, 0]] - desc[inverse[:, 1]], axis=1), seconds
