"""Describing the observations of an evaluation split with any `Descriptor`, straight from the scans:
each frame is loaded once, and every descriptor describes the observations seen in it at their scan
points (the very points the cached patches are centred on). Also which pairs join two points on
horizontal surfaces, where FPR95's false positives gather on real drives (`zoo.eval`)."""
from __future__ import annotations

import time
from collections.abc import Iterator

import numpy as np
from tqdm import tqdm

from datamodules.cache import load_arrays
from datamodules.datamodule import PatchPairDataModule
from datamodules.scans.scan import Scan
from zoo.api import Descriptor
from zoo.handcrafted.neighbourhoods import normals, point_indices


def _frames(dm: PatchPairDataModule, observations: np.ndarray, split: str, desc: str
            ) -> Iterator[tuple[Scan, np.ndarray, np.ndarray]]:
    """Each frame that sees some of `observations`: its scan, the positions in `observations` seen in it,
    and the indices of their scan points. A progress bar per sequence, `desc` before its name."""
    store = dm.store(split)
    part = np.searchsorted(store.offsets, observations, side="right") - 1
    sequences = dm.build(split)
    for p in np.unique(part):
        sel = np.flatnonzero(part == p)
        arrays, _ = load_arrays(store.parts[p])  # the validated part the patches come from
        rows = observations[sel] - store.offsets[p]
        frames, world = arrays["frame"][rows], arrays["world"][rows].astype(np.float64)
        for f in tqdm(np.unique(frames), desc=f"{desc} {sequences[p].name}", unit="frame", leave=False):
            scan = sequences[p][int(f)]
            inv = np.linalg.inv(scan.pose)
            sensor_frame = world[frames == f] @ inv[:3, :3].T + inv[:3, 3]
            yield scan, sel[frames == f], point_indices(scan.points, sensor_frame)


def describe_observations(descriptors: dict[str, Descriptor], dm: PatchPairDataModule, observations: np.ndarray,
                          split: str = "test") -> tuple[dict[str, np.ndarray], dict[str, float]]:
    """(len(observations), size) descriptors per name, and seconds per keypoint per name."""
    out = {name: np.zeros((len(observations), d.size), np.float32) for name, d in descriptors.items()}
    seconds = dict.fromkeys(descriptors, 0.0)
    for scan, here, index in _frames(dm, observations, split, "describe"):
        keys = scan.points[index].astype(np.float64)
        for name, d in descriptors.items():
            start = time.perf_counter()
            out[name][here] = d.describe(scan, keys).descriptors
            seconds[name] += time.perf_counter() - start
    return out, {name: s / max(1, len(observations)) for name, s in seconds.items()}


def on_horizontal_surface(points: np.ndarray, index: np.ndarray, normal_radius: float = 0.5, min_up: float = 0.9
                          ) -> np.ndarray:
    """Whether the scan points `index` of `points` (sensor frame, z up) lie on a horizontal surface (road,
    pavement, roofs, the tops of cars): |normal . z| > `min_up`, normals from the 30 nearest points within
    `normal_radius` (m). Where the rings lie farther apart than that (far from the sensor), a point's
    neighbours are on its own ring and its normal is poorly defined."""
    return np.abs(normals(points, normal_radius)[index, 2]) > min_up


def horizontal_pairs(dm: PatchPairDataModule, pairs: np.ndarray, split: str = "test", normal_radius: float = 0.5,
                     min_up: float = 0.9) -> np.ndarray:
    """(P,) bool: both observations of each pair of `split` lie on a horizontal surface (`on_horizontal_surface`)."""
    unique, inverse = np.unique(pairs, return_inverse=True)
    flat = np.zeros(len(unique), bool)
    for scan, here, index in _frames(dm, unique, split, "normals"):
        flat[here] = on_horizontal_surface(scan.points, index, normal_radius, min_up)
    return flat[inverse.reshape(pairs.shape)].all(axis=1)


def pair_scores(descriptors: dict[str, Descriptor], dm: PatchPairDataModule, pairs: np.ndarray,
                split: str = "test") -> tuple[dict[str, np.ndarray], dict[str, float]]:
    """Scores of `pairs` (observation indices of `split`) per descriptor, and seconds per keypoint."""
    unique, inverse = np.unique(pairs, return_inverse=True)
    inverse = inverse.reshape(pairs.shape)
    described, seconds = describe_observations(descriptors, dm, unique, split)
    return {name: d.score(described[name][inverse[:, 0]], described[name][inverse[:, 1]])
            for name, d in descriptors.items()}, seconds
