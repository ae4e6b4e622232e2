"""SHOT (Tombari, Salti, Di Stefano, ECCV 2010), after PCL's `SHOTEstimation`: 352 values, unit norm.

Local reference frame: eigenvectors of the distance-weighted covariance of the neighbours about the
keypoint (weights R - d); x = largest, z = smallest eigenvector, each sign flipped to point where most
neighbours lie, y = z x x. Descriptor: 32 volumes (8 azimuth sectors x 2 elevations x 2 radial shells
split at R/2), each an 11-bin histogram of cos(normal_i . z); each point votes into its bin and, as PCL
does, into the neighbouring cosine bin (wrapping), the neighbouring azimuth sector, elevation half and
radial shell, with linear weights (PCL's quadrilinear interpolation). Volume index = sector*4 + shell*2
+ upper; compiled, parallel over keypoints, one batched radius search.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from zoo.handcrafted.neighbourhoods import normals, radius_neighbours
from zoo.registry import HANDCRAFTED

BINS = 11
VOLUMES = 32


@HANDCRAFTED.register("shot", size=352)
def shot(points: np.ndarray, keypoints: np.ndarray, radius: float) -> np.ndarray:
    """(K, 352) SHOT of `keypoints` within `radius` in the scan `points` (sensor frame)."""
    points = np.asarray(points, np.float64)
    index, splits = radius_neighbours(points, keypoints, radius)
    out = np.zeros((len(keypoints), VOLUMES * BINS), np.float64)
    _shot(points, normals(points), np.asarray(keypoints, np.float64), index, splits, radius, out)
    return out.astype(np.float32)


@numba.njit(cache=True)
def local_frame(points, keypoint, index, start, stop, radius):
    """SHOT's local reference frame (rows x, y, z), or zeros when the neighbourhood is degenerate."""
    cov = np.zeros((3, 3))
    total = 0.0
    for j in range(start, stop):
        q = points[index[j]] - keypoint
        w = radius - math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2])
        cov += w * np.outer(q, q)
        total += w
    frame = np.zeros((3, 3))
    if stop - start < 5 or total <= 0.0:
        return frame
    _, vecs = np.linalg.eigh(cov / total)
    x, z = vecs[:, 2].copy(), vecs[:, 0].copy()
    pos_x, pos_z = 0, 0
    for j in range(start, stop):
        q = points[index[j]] - keypoint
        pos_x += q @ x >= 0.0
        pos_z += q @ z >= 0.0
    n = stop - start
    if pos_x < n - pos_x:
        x = -x
    if pos_z < n - pos_z:
        z = -z
    frame[0], frame[2] = x, z
    frame[1] = np.cross(z, x)
    return frame


@numba.njit(parallel=True, cache=True)
def _shot(points, normals, keypoints, index, splits, radius, out):
    half, quarter, three_quarter = radius / 2, radius / 4, 3 * radius / 4
    span = math.pi / 4
    for k in numba.prange(len(keypoints)):
        kp = keypoints[k]
        frame = local_frame(points, kp, index, splits[k], splits[k + 1], radius)
        if frame[2, 2] == 0.0 and frame[2, 0] == 0.0 and frame[2, 1] == 0.0:
            continue
        hist = out[k]
        for j in range(splits[k], splits[k + 1]):
            q = points[index[j]] - kp
            d = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2])
            if d < 1e-9:
                continue
            lx, ly, lz = q @ frame[0], q @ frame[1], q @ frame[2]
            cos_n = min(1.0, max(-1.0, normals[index[j]] @ frame[2]))
            azimuth = math.atan2(ly, lx)
            sector = min(int((azimuth + math.pi) / span), 7)
            outer = 1 if d > half else 0
            upper = 1 if lz > 0.0 else 0
            vol = sector * 4 + outer * 2 + upper
            # cosine bins centred on 0..10 (PCL: nr_bins = 10, 11 bins, neighbour wraps modulo 10)
            pos = (1.0 + cos_n) * (BINS - 1) / 2.0
            step = int(math.floor(pos + 0.5))
            frac = pos - step
            weight = 1.0 - abs(frac)
            nb = (step + 1) % (BINS - 1) if frac > 0 else (step - 1 + BINS - 1) % (BINS - 1)
            hist[vol * BINS + nb] += abs(frac)
            # radial shells, centred at R/4 and 3R/4
            if outer:
                dist = (d - three_quarter) / half
                if d > three_quarter:
                    weight += 1.0 - dist
                else:
                    weight += 1.0 + dist
                    hist[(vol - 2) * BINS + step] -= dist
            else:
                dist = (d - quarter) / half
                if d < quarter:
                    weight += 1.0 + dist
                else:
                    weight += 1.0 - dist
                    hist[(vol + 2) * BINS + step] += dist
            # elevation halves, centred at inclinations pi/4 (upper) and 3pi/4 (lower)
            inclination = math.acos(min(1.0, max(-1.0, lz / d)))
            if upper:
                dist = (inclination - math.pi / 4) / (math.pi / 2)
                if inclination < math.pi / 4:
                    weight += 1.0 + dist
                else:
                    weight += 1.0 - dist
                    hist[(vol - 1) * BINS + step] += dist
            else:
                dist = (inclination - 3 * math.pi / 4) / (math.pi / 2)
                if inclination > 3 * math.pi / 4:
                    weight += 1.0 - dist
                else:
                    weight += 1.0 + dist
                    hist[(vol + 1) * BINS + step] -= dist
            # azimuth sectors, neighbour sector wraps
            dist = max(-0.5, min((azimuth + math.pi - sector * span) / span - 0.5, 0.5))
            if dist > 0:
                weight += 1.0 - dist
                hist[((vol + 4) % VOLUMES) * BINS + step] += dist
            else:
                weight += 1.0 + dist
                hist[((vol - 4 + VOLUMES) % VOLUMES) * BINS + step] -= dist
            hist[vol * BINS + step] += weight
        norm = math.sqrt((hist * hist).sum())
        if norm > 0:
            hist /= norm
