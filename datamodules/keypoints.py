"""Keypoints by uniform sampling, as `pcl::UniformSampling`: a voxel grid whose leaf is the sampling
radius, keeping in each occupied voxel the point nearest the voxel centre. Keypoints whose patch cube
holds fewer than `min_points` scan points are dropped (as in the authors' code), and with `min_height` > 0
those less than that high above the ground (the lowest return within 2-3 m horizontally, so sloping
streets keep their kerbs and the ground its own height)."""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from datamodules.errors import DataError
from datamodules.params import config_params
from datamodules.patches import PatchExtractor, PatchParams

GROUND_REACH = 2.0  # m: the ground under a keypoint is the lowest return within this horizontal distance


@dataclass(frozen=True)
class KeypointParams:
    """Config key `data.keypoints`."""

    radius: float = 1.0
    min_points: int = 100
    min_height: float = 0.0

    def __post_init__(self) -> None:
        if not self.radius > 0:
            raise DataError(f"data.keypoints.radius={self.radius}: the sampling radius must be > 0 (m)")
        if self.min_points < 0:
            raise DataError(f"data.keypoints.min_points={self.min_points}: must be >= 0")
        if not self.min_height >= 0:
            raise DataError(f"data.keypoints.min_height={self.min_height}: must be >= 0 (m above the ground; 0 = all)")


def keypoint_params(keypoints: KeypointParams | Mapping | None, recorded: Mapping | None = None) -> KeypointParams:
    """The sampling a descriptor's `describe(scan)` uses: `keypoints` if it is a whole `KeypointParams`, else
    the `recorded` fields (defaults where absent) with the fields of `keypoints` on top."""
    if isinstance(keypoints, KeypointParams):
        return keypoints
    if keypoints is not None and not isinstance(keypoints, Mapping):
        raise DataError(f"keypoints={keypoints!r}: give a mapping of fields to override (e.g. {{'radius': 0.5}})")
    return config_params(KeypointParams, {**(recorded or {}), **(keypoints or {})}, "keypoints")


def uniform_sample(points: np.ndarray, radius: float) -> np.ndarray:
    """Indices of the points nearest the centres of the occupied voxels of leaf `radius`, in voxel order."""
    cells = np.floor(points / radius).astype(np.int64)
    dist = np.linalg.norm(points - (cells + 0.5) * radius, axis=1)
    _, inverse = np.unique(cells, axis=0, return_inverse=True)
    order = np.lexsort((dist, inverse.ravel()))
    first = np.ones(len(order), bool)
    first[1:] = inverse.ravel()[order][1:] != inverse.ravel()[order][:-1]
    return order[first]


def height_above_ground(points: np.ndarray, queries: np.ndarray) -> np.ndarray:
    """(Q,) height of each query above the lowest of `points` in the 5 x 5 grid cells of `GROUND_REACH` / 2
    around it (2 to 3 m horizontally)."""
    cell = GROUND_REACH / 2
    own = np.floor(points[:, :2] / cell).astype(np.int64)
    keys, inverse = np.unique(own, axis=0, return_inverse=True)
    lowest = np.full(len(keys), np.inf)
    np.minimum.at(lowest, inverse.ravel(), points[:, 2])
    packed = keys[:, 0] * (1 << 32) + keys[:, 1]
    at = np.floor(np.asarray(queries)[:, :2] / cell).astype(np.int64)
    ground = np.full(len(at), np.inf)
    for dx in (-2, -1, 0, 1, 2):
        for dy in (-2, -1, 0, 1, 2):
            key = (at[:, 0] + dx) * (1 << 32) + at[:, 1] + dy
            i = np.minimum(np.searchsorted(packed, key), len(packed) - 1)
            ground = np.minimum(ground, np.where(packed[i] == key, lowest[i], np.inf))
    return np.asarray(queries)[:, 2] - ground


def select_keypoints(points: np.ndarray, extractor: PatchExtractor, params: KeypointParams) -> np.ndarray:
    """Uniformly sampled keypoint indices whose cube (the extractor's) holds at least `min_points` points and
    that lie at least `min_height` above the ground."""
    index = uniform_sample(points, params.radius)
    if params.min_height > 0:
        index = index[height_above_ground(points, points[index]) >= params.min_height]
    return index[extractor.counts(points[index]) >= params.min_points]


def sample_keypoints(points: np.ndarray, intensity: np.ndarray, patch: PatchParams, params: KeypointParams,
                     extractor: PatchExtractor | None = None) -> np.ndarray:
    """(K, 3) float64 keypoint positions of a scan as the training data samples them, `min_points` counted in
    the cube of `patch`; `extractor`: this scan's `PatchExtractor` of `patch` to reuse (its cells, normals)."""
    extractor = extractor or PatchExtractor(points, intensity, patch)
    return points[select_keypoints(points, extractor, params)].astype(np.float64)
