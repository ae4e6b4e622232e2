"""Static objects seen in two scans, for the alignment experiment: each one's points in scan a and in scan b.

From the simulator: instances by object id, of the static classes asked for (parked cars and vans,
poles, signs, trees, bushes, wall pieces), seen in both scans. From any other source: ground removal
(Open3D `segment_plane`), then Open3D DBSCAN on a voxel grid (one point per occupied `voxel`, labels
spread back to the points of the voxel: much the same clusters as DBSCAN on all points, in 0.15 s
instead of 31 s on a simulated HDL-64E scan), and clusters associated between the scans through the
ground-truth motion: a cluster of scan a, moved into scan b, pairs with the cluster of b that holds most
of its points' nearest neighbours within `overlap_radius`; the pair is kept as static when at least
`min_overlap` of the points of each side lie within `overlap_radius` of the other side (a moving car,
shifted by its own motion, fails). Each side must have `min_points` to `max_points` points (the paper's
objects: 199-1,517).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d

from datamodules.errors import DataError
from datamodules.scans.scan import Scan
from datamodules.tracks import NearestIndex
from zoo.registration.motion import transform

SOURCES = ("auto", "ids", "clusters")


@dataclass(frozen=True)
class ObjectParams:
    """Config key `objects`."""

    source: str = "auto"  # ids (the simulator's instances) | clusters (DBSCAN) | auto: ids where scans have them
    classes: tuple[str, ...] = ("car", "pole", "sign", "tree", "bush", "wall")
    min_points: int = 150
    max_points: int = 4000
    ground_distance: float = 0.2  # plane inlier distance (m)
    ground_iterations: int = 1000
    voxel: float = 0.15           # DBSCAN grid (m)
    eps: float = 0.5              # DBSCAN neighbourhood (m)
    min_voxels: int = 3           # DBSCAN core size (occupied voxels)
    overlap_radius: float = 0.2   # m
    min_overlap: float = 0.5

    def __post_init__(self) -> None:
        if self.source not in SOURCES:
            raise DataError(f"objects.source={self.source!r}: choose from {', '.join(SOURCES)}")
        if not 0 < self.min_points <= self.max_points:
            raise DataError(f"objects: min_points={self.min_points}, max_points={self.max_points}; "
                            "need 0 < min_points <= max_points")
        for key in ("ground_distance", "voxel", "eps", "overlap_radius"):
            if not getattr(self, key) > 0:
                raise DataError(f"objects.{key}={getattr(self, key)}: must be > 0 (m)")
        if not 0 < self.min_overlap <= 1:
            raise DataError(f"objects.min_overlap={self.min_overlap}: must be in (0, 1]")


@dataclass(frozen=True)
class SceneObject:
    """One object: its id (instance or cluster of scan a), class ('cluster' for DBSCAN objects) and its
    point indices in scan a and in scan b."""

    id: int
    label: str
    a: np.ndarray
    b: np.ndarray


def object_source(params: ObjectParams, scan: Scan, classes: dict[int, str] | None) -> str:
    """'ids' or 'clusters': where `params.source` takes the objects of scans like `scan` from."""
    if params.source != "auto":
        return params.source
    return "ids" if classes is not None and scan.object_ids is not None else "clusters"


def static_objects(a: Scan, b: Scan, motion: np.ndarray, params: ObjectParams,
                   classes: dict[int, str] | None = None) -> list[SceneObject]:
    """The static objects of scans a and b; `motion` (4, 4) maps a's sensor frame into b's; `classes`:
    the simulator's id -> class, for `object_source` 'ids'."""
    if object_source(params, a, classes) == "clusters":
        return cluster_objects(a.points, b.points, motion, params)
    if classes is None or a.object_ids is None or b.object_ids is None:
        raise DataError("objects.source=ids: these scans carry no object ids (only the simulator's do); "
                        "use objects.source=clusters")
    return instance_objects(a.object_ids, b.object_ids, classes, params)


def instance_objects(ids_a: np.ndarray, ids_b: np.ndarray, classes: dict[int, str],
                     params: ObjectParams) -> list[SceneObject]:
    """Simulator instances of `params.classes` with `min_points`..`max_points` returns in both scans."""
    wanted = np.array([k for k, name in classes.items() if name in params.classes], np.int64)
    size = max(ids_a.max(initial=0), ids_b.max(initial=0), wanted.max(initial=0)) + 1
    counts_a, counts_b = (np.bincount(ids, minlength=size) for ids in (ids_a, ids_b))
    keep = [k for k in wanted if all(params.min_points <= c[k] <= params.max_points for c in (counts_a, counts_b))]
    return [SceneObject(int(k), classes[int(k)], np.flatnonzero(ids_a == k), np.flatnonzero(ids_b == k))
            for k in sorted(keep)]


def ground_mask(points: np.ndarray, params: ObjectParams) -> np.ndarray:
    """(N,) True on the dominant plane (Open3D `segment_plane`, seeded)."""
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, np.float64)))
    o3d.utility.random.seed(0)
    _, inliers = cloud.segment_plane(params.ground_distance, 3, params.ground_iterations)
    mask = np.zeros(len(points), bool)
    mask[inliers] = True
    return mask


def clusters(points: np.ndarray, params: ObjectParams) -> np.ndarray:
    """(N,) DBSCAN cluster labels of the points off the ground (-1: ground or noise)."""
    labels = np.full(len(points), -1, np.int64)
    off = np.flatnonzero(~ground_mask(points, params))
    if len(off) == 0:
        return labels
    _, cell, count = np.unique(np.floor(points[off] / params.voxel).astype(np.int64), axis=0,
                               return_inverse=True, return_counts=True)
    cell = cell.ravel()
    centres = np.zeros((len(count), 3))
    np.add.at(centres, cell, points[off])
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(centres / count[:, None]))
    labels[off] = np.asarray(cloud.cluster_dbscan(params.eps, params.min_voxels))[cell]
    return labels


def cluster_objects(points_a: np.ndarray, points_b: np.ndarray, motion: np.ndarray,
                    params: ObjectParams) -> list[SceneObject]:
    """DBSCAN clusters of scan a associated with those of scan b through `motion`, static ones only."""
    la, lb = clusters(points_a, params), clusters(points_b, params)
    sizes_a, sizes_b = (np.bincount(labels[labels >= 0], minlength=1) for labels in (la, lb))
    gated_a, gated_b = ((s >= params.min_points) & (s <= params.max_points) for s in (sizes_a, sizes_b))
    ia, ib = np.flatnonzero(gated_a[np.maximum(la, 0)] & (la >= 0)), np.flatnonzero(lb >= 0)
    if len(ia) == 0 or len(ib) == 0:
        return []
    moved = transform(motion, points_a[ia])
    nb = len(sizes_b)
    hit, dist = NearestIndex(points_b[ib]).query(moved)
    near = dist <= params.overlap_radius
    pair, votes = _pair_counts(la[ia][near], lb[ib][hit[near]], nb)
    hit, dist = NearestIndex(moved).query(points_b[ib])
    near = dist <= params.overlap_radius
    back = dict(zip(*_pair_counts(la[ia][hit[near]], lb[ib][near], nb)))
    best = np.lexsort((-votes, pair // nb))  # per cluster of a, the cluster of b with most near neighbours
    first = best[np.diff(pair[best] // nb, prepend=-1) != 0]
    objects = []
    for p, v in zip(pair[first], votes[first]):
        i, j = divmod(int(p), nb)
        if gated_b[j] and v >= params.min_overlap * sizes_a[i] and back.get(p, 0) >= params.min_overlap * sizes_b[j]:
            objects.append(SceneObject(i, "cluster", np.flatnonzero(la == i), np.flatnonzero(lb == j)))
    return objects


def _pair_counts(ka: np.ndarray, kb: np.ndarray, nb: int) -> tuple[np.ndarray, np.ndarray]:
    """Distinct (ka, kb) label pairs, encoded ka * nb + kb in increasing order, and their counts."""
    return np.unique(ka * nb + kb, return_counts=True)
