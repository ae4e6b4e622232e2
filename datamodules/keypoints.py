"""Keypoints by uniform sampling, as `pcl::UniformSampling`: a voxel grid whose leaf is the sampling
radius, keeping in each occupied voxel the point nearest the voxel centre. Keypoints whose patch cube
holds fewer than `min_points` scan points are dropped (as in the authors' code)."""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from datamodules.errors import DataError
from datamodules.params import config_params
from datamodules.patches import PatchExtractor, PatchParams


@dataclass(frozen=True)
class KeypointParams:
    """Config key `data.keypoints`."""

    radius: float = 1.0
    min_points: int = 100

    def __post_init__(self) -> None:
        if not self.radius > 0:
            raise DataError(f"data.keypoints.radius={self.radius}: the sampling radius must be > 0 (m)")
        if self.min_points < 0:
            raise DataError(f"data.keypoints.min_points={self.min_points}: must be >= 0")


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


def select_keypoints(points: np.ndarray, extractor: PatchExtractor, params: KeypointParams) -> np.ndarray:
    """Uniformly sampled keypoint indices whose cube (the extractor's) holds at least `min_points` points."""
    index = uniform_sample(points, params.radius)
    return index[extractor.counts(points[index]) >= params.min_points]


def sample_keypoints(points: np.ndarray, intensity: np.ndarray, patch: PatchParams, params: KeypointParams) -> np.ndarray:
    """(K, 3) float64 keypoint positions of a scan as the training data samples them, `min_points` counted in
    the cube of `patch`."""
    extractor = PatchExtractor(points, intensity, patch)
    return points[select_keypoints(points, extractor, params)].astype(np.float64)
