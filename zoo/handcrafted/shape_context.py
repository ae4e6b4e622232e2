"""3D shape context (Frome et al., ECCV 2004), after PCL's `ShapeContext3DEstimation`: 1980 values.

The north pole is the surface normal at the keypoint; the azimuth reference is a random direction in
the tangent plane, drawn from a fixed seed (as PCL does: the descriptor is defined up to a rotation
about the normal, which matching can undo by trying the 15 azimuth shifts — `azimuth_shifts`). Bins:
11 radial, log-spaced from `min_radius` to R, x 12 elevation x 15 azimuth; each neighbour votes
1 / (rho * V^(1/3)), rho = points within `density_radius` of it, V = the bin's volume.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from zoo.handcrafted.neighbourhoods import normals, point_indices, radius_neighbours
from zoo.registry import HANDCRAFTED

RADIAL, ELEVATION, AZIMUTH = 11, 12, 15


@HANDCRAFTED.register("3dsc", size=1980)
def shape_context_3d(points: np.ndarray, keypoints: np.ndarray, radius: float, min_radius_ratio: float = 0.1,
                     density_ratio: float = 0.2, seed: int = 12345) -> np.ndarray:
    """(K, 1980) 3DSC of `keypoints` within `radius` in the scan `points` (sensor frame)."""
    points = np.asarray(points, np.float64)
    keypoints = np.asarray(keypoints, np.float64)
    index, splits = radius_neighbours(points, keypoints, radius)
    used = np.unique(index)
    density = np.zeros(len(points))
    density[used] = np.diff(radius_neighbours(points, points[used], density_ratio * radius)[1])
    pole = normals(points)[point_indices(points, keypoints)]
    reference = np.random.default_rng(seed).uniform(-1.0, 1.0, (len(keypoints), 3))
    edges = np.exp(np.linspace(np.log(min_radius_ratio * radius), np.log(radius), RADIAL + 1))
    out = np.zeros((len(keypoints), RADIAL * ELEVATION * AZIMUTH))
    _shape_context(points, keypoints, pole, reference, index, splits, density, edges, out)
    return out.astype(np.float32)


def azimuth_shifts(descriptor: np.ndarray) -> np.ndarray:
    """(15, 1980) the descriptor rotated by each of the 15 azimuth bins about the normal."""
    grid = descriptor.reshape(RADIAL, ELEVATION, AZIMUTH)
    return np.stack([np.roll(grid, s, axis=2).ravel() for s in range(AZIMUTH)])


@numba.njit(parallel=True, cache=True)
def _shape_context(points, keypoints, poles, reference, index, splits, density, edges, out):
    log_min, log_span = math.log(edges[0]), math.log(edges[-1]) - math.log(edges[0])
    d_phi = 2 * math.pi / AZIMUTH
    d_theta = math.pi / ELEVATION
    for k in numba.prange(len(keypoints)):
        z = poles[k]
        x = reference[k] - (reference[k] @ z) * z
        x /= math.sqrt(x @ x)
        y = np.cross(z, x)
        for j in range(splits[k], splits[k + 1]):
            p = index[j]
            q = points[p] - keypoints[k]
            r = math.sqrt(q @ q)
            if r < edges[0] or density[p] == 0:
                continue
            rb = min(int((math.log(r) - log_min) / log_span * RADIAL), RADIAL - 1)
            theta = math.acos(min(1.0, max(-1.0, (q @ z) / r)))
            eb = min(int(theta / d_theta), ELEVATION - 1)
            phi = math.atan2(q @ y, q @ x) + math.pi
            ab = min(int(phi / d_phi), AZIMUTH - 1)
            shell = (edges[rb + 1] ** 3 - edges[rb] ** 3) / 3.0
            volume = shell * (math.cos(eb * d_theta) - math.cos((eb + 1) * d_theta)) * d_phi
            out[k, (rb * ELEVATION + eb) * AZIMUTH + ab] += 1.0 / (density[p] * volume ** (1.0 / 3.0))
