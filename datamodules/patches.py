"""64x64x(2 x scales) surface patches around keypoints, extracted for all keypoints of a scan at once.

A patch is the cube of edge `cube_size` centred on a keypoint, split into `resolution` x `resolution` x 1
voxels along (right, up); the single voxel layer spans the whole cube along the depth axis.
Frames (`frame`, `datamodules.frames`): depth = a horizontal direction per keypoint — `view` the bearing
from the sensor, `sensor` the sensor's x axis, `surface` the local surface's own, `scene` the scan's dominant
wall direction; `turns` quarter turns of it on request (`PatchExtractor`); up = sensor z; right =
depth x up, the right of a viewer looking along depth (so the patch shows the surface unmirrored, as seen
from its front).
Row 0 is the top of the cube, column 0 its left (-right) side.

Channels: `depth` — mean signed offset of the voxel's points from the keypoint along the depth axis,
mapped from [-cube/2, cube/2] to [0, 1]; `intensity` — mean intensity, in [0, 1].
Scales (`scales`): the patch may hold the same keypoint at several cube edges (multiples of `cube_size`),
one (depth, intensity) pair of channels per scale, in the order given: `[1.0, 1.5]` gives 4 channels, the
1.6 m cube's then the 2.4 m cube's. Flat ground seen edge-on fills only a row or two of one cube; the
larger cube adds the context that tells such spots apart (the training config's default: `[1.0, 2.5]`,
1.6 + 4 m; `PatchParams()` is the paper's single cube). Keypoints' `min_points` count in `cube_size`.
Empty voxels: stored as code 0 in uint8 patches, where occupied voxels use codes 1..255 for [0, 1];
decoded (`decode`) they read `EMPTY` = -1, outside the [0, 1] range of every occupied voxel, so a
voxel holding a dark or zero-offset surface is never mistaken for an empty one.

Speed: the scan is first pre-aggregated once into cells of 1/`grid_factor` patch voxels (count,
coordinate sums and intensity sum per cell; both channels are means of quantities linear in the point,
so the cell's centroid stands for its points exactly up to sub-voxel alignment).
The cells are bucketed by cube half-edges; one compiled pass over all keypoints (parallel, no Python
loop) visits the buckets each cube overlaps and scatter-adds into the 64x64 grid. The work per patch is
then bounded by the number of cells, not points, so it barely grows with the cube size.
`grid_factor: 0` skips the pre-aggregation (every point its own cell: exact, slower on big cubes).
The default 1.0 (cells of one voxel, axis-aligned in the sensor frame) keeps 98.5% of the exact patch's
occupied voxels and the per-patch time at 6.4 m within 3x of 0.4 m; 1.5 and 2.0 are closer to exact
(99.97%, 99.999%) and about 3.5x. Because the cells are aligned with the sensor axes, a view patch of a
scan turned about z equals the unturned one exactly only on the exact path, and up to sub-voxel
shifts of the cell centroids (86% of occupied voxels identical within one code at 1.0) otherwise.
"""
from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from datamodules.errors import DataError
from datamodules.frames import (FRAMES, NORMAL_VOXEL, quarter_turns, scene_direction, surface_directions,
                                surface_normals, view_directions)
from datamodules.params import number_tuple

CHANNELS = ("depth", "intensity")
EMPTY = -1.0
_OFFSET = 1 << 20  # cell and bucket indices are packed into one int64 as 3 x 21 bits
numba.config.THREADING_LAYER = "workqueue"  # always available; the TBB found here is too old
BUCKETS_PER_EDGE = 4  # buckets of cube/4: a turned cube visits about 1.8x its own footprint


@dataclass(frozen=True)
class PatchParams:
    """Patch definition (config key `data.patch`)."""

    cube_size: float = 1.6
    resolution: int = 64
    frame: str = "view"
    grid_factor: float = 1.0
    scales: tuple[float, ...] = (1.0,)

    def __post_init__(self) -> None:
        if not self.cube_size > 0:
            raise DataError(f"data.patch.cube_size={self.cube_size}: must be > 0 (edge of the cube, m)")
        scales = number_tuple(self.scales)
        if not scales or not all(s > 0 for s in scales) or len(set(scales)) < len(scales):
            shown = list(self.scales) if isinstance(self.scales, (list, tuple)) else self.scales
            raise DataError(f"data.patch.scales={shown}: give one or more distinct cube edges as multiples of "
                            "cube_size, each > 0 (e.g. [1.0, 1.5])")
        object.__setattr__(self, "scales", scales)
        if self.resolution < 2:
            raise DataError(f"data.patch.resolution={self.resolution}: must be at least 2")
        if self.frame not in FRAMES:
            raise DataError(f"data.patch.frame={self.frame!r}: use one of {', '.join(FRAMES)}")
        if self.grid_factor < 0:
            raise DataError(f"data.patch.grid_factor={self.grid_factor}: must be >= 0 (0 = exact)")

    @property
    def cubes(self) -> tuple[float, ...]:
        """The cube edge of each scale (m)."""
        return tuple(self.cube_size * s for s in self.scales)

    @property
    def code_channels(self) -> int:
        """Channels of an encoded patch: (depth, intensity) per scale."""
        return len(CHANNELS) * len(self.scales)


def channel_names(channels: tuple[str, ...], patch: PatchParams) -> tuple[str, ...]:
    """Names of a decoded patch's channels: `channels`, then per scale with its cube where there are several."""
    if len(patch.scales) == 1:
        return tuple(channels)
    return tuple(f"{c} {cube:g} m" for cube in patch.cubes for c in channels)


def _pack(cells: np.ndarray) -> np.ndarray:
    c = cells + _OFFSET
    return (c[:, 0] << 42) | (c[:, 1] << 21) | c[:, 2]


class _Cells:
    """A scan pre-aggregated for one cube edge: cells sorted into buckets of a quarter cube."""

    def __init__(self, points: np.ndarray, intensity: np.ndarray, cube: float, params: PatchParams):
        self.cube, self.params = cube, params
        if params.grid_factor > 0:
            cell = cube / params.resolution / params.grid_factor
            key = _pack(np.floor(points / cell).astype(np.int64))
            _, inverse, weight = np.unique(key, return_inverse=True, return_counts=True)
            sums = np.stack([np.bincount(inverse, points[:, i], len(weight)) for i in range(3)], 1)
            centroid = sums / weight[:, None]
            isum = np.bincount(inverse, intensity, len(weight))
        else:
            centroid, weight, isum = points, np.ones(len(points)), intensity
        bkey = _pack(np.floor(centroid / (cube / BUCKETS_PER_EDGE)).astype(np.int64))
        order = np.argsort(bkey, kind="stable")
        self.bucket_keys, starts = np.unique(bkey[order], return_index=True)
        self.bucket_starts = np.append(starts, len(order)).astype(np.int64)
        self.centroid = np.ascontiguousarray(centroid[order])
        self.weight = np.ascontiguousarray(weight[order], np.float64)
        self.isum = np.ascontiguousarray(isum[order], np.float64)

    def run(self, keypoints: np.ndarray, directions: np.ndarray, counts_only: bool, out: np.ndarray | None = None,
            channel: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """uint8 (K, 2, R, R) patches with depth along `directions` (K, 2) (R = 1 when `counts_only`) and
        points per cube (K,); with `out` (K, C, R, R, zeros) the patches are written into its channels
        `channel` and `channel + 1` instead, and `out` is returned."""
        params = self.params
        # Visit keypoints in bucket order, so neighbouring cubes read the same cells from cache; each patch is
        # written at its keypoint's own row.
        order = np.argsort(_pack(np.floor(keypoints / (self.cube / BUCKETS_PER_EDGE)).astype(np.int64)))
        res = 1 if counts_only else params.resolution
        if out is None:
            out = np.zeros((len(keypoints), 2, res, res), np.uint8)
        counts = np.zeros(len(keypoints), np.int64)
        _extract(self.centroid, self.weight, self.isum, self.bucket_keys, self.bucket_starts,
                 np.ascontiguousarray(keypoints[order]), np.ascontiguousarray(directions[order], np.float64),
                 order, self.cube, params.resolution, counts_only, out, channel, counts)
        return out, counts


class PatchExtractor:
    """Per-scan structure answering patch and point-count queries for many keypoints at once."""

    def __init__(self, points: np.ndarray, intensity: np.ndarray, params: PatchParams, turns: int = 0):
        """`turns`: quarter turns (counter-clockwise about z) added to every patch's frame; a cube's point count
        does not change with them."""
        self.params, self.turns = params, turns
        self.points = np.asarray(points, np.float64)
        self.intensity = np.asarray(intensity, np.float64)
        self._cells: dict[float, _Cells] = {}
        self._normals: tuple[np.ndarray, np.ndarray] | None = None

    def _at(self, cube: float) -> _Cells:
        if cube not in self._cells:
            self._cells[cube] = _Cells(self.points, self.intensity, cube, self.params)
        return self._cells[cube]

    def directions(self, keypoints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(K, 2) depth directions of the keypoints' patches in the patch frame, and (K,) whether the frame is
        defined there (always for `view` and `sensor`; `surface` falls back to `view`, `scene` to `sensor`)."""
        keypoints = np.asarray(keypoints, np.float64).reshape(-1, 3)
        frame = self.params.frame
        if frame == "view":
            directions, defined = view_directions(keypoints), np.ones(len(keypoints), bool)
        elif frame == "sensor":
            directions, defined = np.tile([1.0, 0.0], (len(keypoints), 1)), np.ones(len(keypoints), bool)
        elif frame == "surface":
            directions, defined = surface_directions(*self.normals, keypoints, self.params.cube_size / 2)
        else:
            direction, known = scene_direction(self.normals[1])
            directions, defined = np.tile(direction, (len(keypoints), 1)), np.full(len(keypoints), known)
        return quarter_turns(directions, self.turns), defined

    def turned(self, turns: int) -> PatchExtractor:
        """This extractor at another number of quarter turns, sharing its cells and (surface and scene frames)
        its normals."""
        other = PatchExtractor(self.points, self.intensity, self.params, turns)
        other._cells = self._cells
        if self.params.frame in ("surface", "scene"):
            other._normals = self.normals
        return other

    @property
    def normals(self) -> tuple[np.ndarray, np.ndarray]:
        """The scan thinned for normals and its normals (`frames.surface_normals`), estimated once."""
        if self._normals is None:
            self._normals = surface_normals(self.points, self.params.cube_size * NORMAL_VOXEL)
        return self._normals

    def patches(self, keypoints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """uint8 patches (K, 2 x scales, R, R) — channels (depth, intensity) per scale, 0 = empty — and
        points per `cube_size` cube (K,)."""
        keypoints = np.asarray(keypoints, np.float64).reshape(-1, 3)
        directions = self.directions(keypoints)[0]
        res = self.params.resolution
        patches = np.zeros((len(keypoints), 2 * len(self.params.cubes), res, res), np.uint8)
        counts = [self._at(cube).run(keypoints, directions, False, patches, 2 * i)[1]
                  for i, cube in enumerate(self.params.cubes)]
        if 1.0 in self.params.scales:  # that pass counted the points of the cube_size cube
            return patches, counts[self.params.scales.index(1.0)]
        return patches, self.counts(keypoints)

    def counts(self, keypoints: np.ndarray) -> np.ndarray:
        """Number of scan points inside each keypoint's `cube_size` cube (K,)."""
        keypoints = np.asarray(keypoints, np.float64).reshape(-1, 3)
        return self._at(self.params.cube_size).run(keypoints, self.directions(keypoints)[0], True)[1]


def extract_patches(points: np.ndarray, intensity: np.ndarray, keypoints: np.ndarray,
                    params: PatchParams) -> tuple[np.ndarray, np.ndarray]:
    """Patches of `keypoints` (all in the scan's sensor frame); see `PatchExtractor.patches`."""
    return PatchExtractor(points, intensity, params).patches(keypoints)


_CODES = np.arange(256, dtype=np.float32)
_VALUES = np.where(_CODES == 0, np.float32(EMPTY), (_CODES - 1.0) / 254.0).astype(np.float32)  # decode's table


def decode(codes: np.ndarray, channels: tuple[str, ...] = CHANNELS) -> np.ndarray:
    """uint8 patches (..., 2 x scales, R, R) to float32 in [0, 1] with `EMPTY` for empty voxels, keeping
    `channels` of every scale (scale-major: (..., len(channels) x scales, R, R))."""
    unknown = [c for c in channels if c not in CHANNELS]
    if unknown or not channels:
        raise DataError(f"data.channels={list(channels)}: choose from {list(CHANNELS)}")
    scales, rest = divmod(codes.shape[-3], len(CHANNELS))
    if rest:
        raise DataError(f"patches of {codes.shape[-3]} channels: expected (depth, intensity) per scale")
    keep = [s * len(CHANNELS) + CHANNELS.index(c) for s in range(scales) for c in channels]
    return _VALUES[codes if keep == list(range(codes.shape[-3])) else codes[..., keep, :, :]]


@numba.njit(parallel=True, cache=True)
def _extract(centroid, weight, isum, bucket_keys, bucket_starts, keypoints, directions, rows, cube, res, counts_only,
             out, channel, counts):
    """All keypoints in parallel chunks; each chunk reuses one accumulator, clearing only touched voxels.
    Keypoint k's patch goes to out[rows[k], channel:channel + 2] and its count to counts[rows[k]]."""
    chunks = min(len(keypoints), 64)
    for c in numba.prange(chunks):
        acc = np.zeros((3, res, res), np.float32)
        touched = np.empty(res * res, np.int64)
        for k in range(c, len(keypoints), chunks):
            _one(centroid, weight, isum, bucket_keys, bucket_starts, keypoints, directions, k, rows[k], cube, res,
                 counts_only, out, channel, counts, acc, touched)


@numba.njit(cache=True)
def _one(centroid, weight, isum, bucket_keys, bucket_starts, keypoints, directions, k, row_out, cube, res,
         counts_only, out, channel, counts, acc, touched):
    half = cube / 2.0
    scale = res / cube
    kx, ky, kz = keypoints[k, 0], keypoints[k, 1], keypoints[k, 2]
    dx, dy = directions[k, 0], directions[k, 1]
    rx, ry = dy, -dx  # right = depth x up
    total = 0.0
    n_touched = 0
    b = cube / BUCKETS_PER_EDGE
    reach = half * 1.4142135623730951 + b  # horizontal extent of a cube turned about z, plus a bucket
    margin = half + b * 0.7071067811865476  # a bucket column overlaps the cube only if its centre is this near
    z_lo = ((int(np.floor((kz - half) / b)) + 1048576))
    z_hi = ((int(np.floor((kz + half) / b)) + 1048576))
    for bx in range(int(np.floor((kx - reach) / b)), int(np.floor((kx + reach) / b)) + 1):
        cx = (bx + 0.5) * b - kx
        for by in range(int(np.floor((ky - reach) / b)), int(np.floor((ky + reach) / b)) + 1):
            cy = (by + 0.5) * b - ky
            if abs(cx * dx + cy * dy) > margin or abs(cx * rx + cy * ry) > margin:
                continue
            column = ((bx + 1048576) << 42) | ((by + 1048576) << 21)
            i = np.searchsorted(bucket_keys, column | z_lo)
            while i < len(bucket_keys) and bucket_keys[i] <= (column | z_hi):
                for j in range(bucket_starts[i], bucket_starts[i + 1]):
                    ox = centroid[j, 0] - kx
                    oy = centroid[j, 1] - ky
                    up = centroid[j, 2] - kz
                    depth = ox * dx + oy * dy
                    right = ox * rx + oy * ry
                    if abs(depth) > half or abs(right) >= half or abs(up) >= half:
                        continue
                    w = weight[j]
                    total += w
                    if counts_only:
                        continue
                    col = min(int((right + half) * scale), res - 1)
                    row = min(int((half - up) * scale), res - 1)
                    if acc[0, row, col] == 0.0:
                        touched[n_touched] = row * res + col
                        n_touched += 1
                    acc[0, row, col] += w
                    acc[1, row, col] += w * depth
                    acc[2, row, col] += isum[j]
                i += 1
    counts[row_out] = int(round(total))
    for t in range(n_touched):
        row, col = touched[t] // res, touched[t] % res
        w = acc[0, row, col]
        d = min(max(acc[1, row, col] / w / cube + 0.5, 0.0), 1.0)
        i = min(max(acc[2, row, col] / w, 0.0), 1.0)
        out[row_out, channel, row, col] = 1 + int(round(d * 254.0))
        out[row_out, channel + 1, row, col] = 1 + int(round(i * 254.0))
        acc[0, row, col] = 0.0
        acc[1, row, col] = 0.0
        acc[2, row, col] = 0.0
