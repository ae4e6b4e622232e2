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
from zoo.descriptors.base import Descriptor
from zoo.handcrafted.neighbourhoods import normals, point_indices


def _frames(dm: PatchPairDataModule, observations: np.ndarray, split: str
            ) -> Iterator[tuple[Scan, np.ndarray, np.ndarray]]:
    """Each frame that sees some of `observations`: its scan, the positions in `observations` seen in it,
    and the indices of their scan points. A progress bar per sequence."""
    store = dm.store(split)
    part = np.searchsorted(store.offsets, observations, side="right") - 1
    sequences = dm.build(split)
    for p in np.unique(part):
        sel = np.flatnonzero(part == p)
        arrays, _ = load_arrays(store.parts[p])  # the validated part the patches come from
        rows = observations[sel] - store.offsets[p]
        frames, world = arrays["frame"][rows], arrays["world"][rows].astype(np.float64)
        for f in tqdm(np.unique(frames), desc=f"describe {sequences[p].name}", unit="frame", leave=False):
            scan = sequences[p][int(f)]
            inv = np.linalg.inv(scan.pose)
            sensor_frame = world[frames == f] @ inv[:3, :3].T + inv[:3, 3]
            yield scan, sel[frames == f], point_indices(scan.points, sensor_frame)


def describe_observations(descriptors: dict[str, Descriptor], dm: PatchPairDataModule, observations: np.ndarray,
                          split: str = "test", surfaces: dict | None = None
                          ) -> tuple[dict[str, np.ndarray], dict[str, float], np.ndarray | None]:
    """(len(observations), size) descriptors per name, seconds per keypoint per name and, given `surfaces`
    (`on_horizontal_surface`'s `normal_radius` and `min_up`), whether each observation lies on a horizontal
    surface (else None), all in one pass over the frames."""
    out = {name: np.zeros((len(observations), d.size), np.float32) for name, d in descriptors.items()}
    seconds = dict.fromkeys(descriptors, 0.0)
    flat = None if surfaces is None else np.zeros(len(observations), bool)
    for scan, here, index in _frames(dm, observations, split):
        if flat is not None:
            flat[here] = on_horizontal_surface(scan.points, index, **surfaces)
        keys = scan.points[index].astype(np.float64)
        for name, d in descriptors.items():
            start = time.perf_counter()
            out[name][here] = d.describe(scan, keys).descriptors
            seconds[name] += time.perf_counter() - start
    return out, {name: s / max(1, len(observations)) for name, s in seconds.items()}, flat


def on_horizontal_surface(points: np.ndarray, index: np.ndarray, normal_radius: float = 0.5, min_up: float = 0.9
                          ) -> np.ndarray:
    """Whether the scan points `index` of `points` (sensor frame, z up) lie on a horizontal surface (road,
    pavement, roofs, the tops of cars): |normal . z| > `min_up`, normals from the 30 nearest points within
    `normal_radius` (m). Where the rings lie farther apart than that (far from the sensor), a point's
    neighbours are on its own ring and its normal is poorly defined."""
    return np.abs(normals(points, normal_radius)[index, 2]) > min_up


def pair_scores(descriptors: dict[str, Descriptor], dm: PatchPairDataModule, pairs: np.ndarray,
                split: str = "test", surfaces: dict | None = None
                ) -> tuple[dict[str, np.ndarray], dict[str, float], np.ndarray | None]:
    """Scores of `pairs` (observation indices of `split`) per descriptor, seconds per keypoint and, given
    `surfaces` (see `describe_observations`), whether both observations of each pair lie on a horizontal
    surface (else None)."""
    unique, inverse = np.unique(pairs, return_inverse=True)
    inverse = inverse.reshape(pairs.shape)
    described, seconds, flat = describe_observations(descriptors, dm, unique, split, surfaces)
    return ({name: d.score(described[name][inverse[:, 0]], described[name][inverse[:, 1]])
             for name, d in descriptors.items()}, seconds, None if flat is None else flat[inverse].all(axis=1))
