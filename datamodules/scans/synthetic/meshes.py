"""Triangle-mesh primitives and the `MeshBuilder` that gathers them with per-triangle reflectivity and ids."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d

_BOX_TRIANGLES = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                           [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]])
_CORNERS = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0],
                     [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], np.float64) * [0.5, 0.5, 1.0]


def yaw_matrix(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def box(size, base, yaw: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Box of `size` (sx, sy, sz) standing on `base` (centre of its bottom face), rotated by `yaw`."""
    vertices = (_CORNERS * np.asarray(size, np.float64)) @ yaw_matrix(yaw).T + np.asarray(base, np.float64)
    return vertices, _BOX_TRIANGLES


def cylinder(radius: float, height: float, base, segments: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Upright closed cylinder standing on `base`."""
    mesh = o3d.geometry.TriangleMesh.create_cylinder(radius, height, segments, 1)
    vertices = np.asarray(mesh.vertices) + np.asarray(base, np.float64) + [0.0, 0.0, height / 2]
    return vertices, np.asarray(mesh.triangles)


def blob(radius, centre, rng: np.random.Generator, roughness: float = 0.15) -> tuple[np.ndarray, np.ndarray]:
    """A lumpy ellipsoid (tree crown, bush): a sphere with seeded radial noise, scaled per axis."""
    mesh = o3d.geometry.TriangleMesh.create_sphere(1.0, 8)
    unit = np.asarray(mesh.vertices)
    bumps = 1.0 + roughness * rng.uniform(-1.0, 1.0, (len(unit), 1))
    return unit * bumps * np.asarray(radius, np.float64) + np.asarray(centre, np.float64), np.asarray(mesh.triangles)


def tiles(x0: float, x1: float, y0: float, y1: float, z: float, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """A horizontal rectangle split into square tiles; two triangles per tile, tile-major order."""
    xs = np.arange(x0, x1, cell)
    ys = np.arange(y0, y1, cell)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    gx, gy = gx.ravel(), gy.ravel()
    ex, ey = np.minimum(gx + cell, x1), np.minimum(gy + cell, y1)
    corners = np.stack([np.stack([gx, gy], -1), np.stack([ex, gy], -1),
                        np.stack([ex, ey], -1), np.stack([gx, ey], -1)], 1)
    vertices = np.concatenate([corners.reshape(-1, 2), np.full((4 * len(gx), 1), z)], axis=1)
    base = 4 * np.arange(len(gx))[:, None]
    triangles = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]], axis=1).reshape(-1, 3)
    return vertices, triangles


@dataclass(frozen=True)
class Mesh:
    """A triangle soup with per-triangle reflectivity, object id and scatter (mean depth (m) to which
    returns penetrate the surface: foliage), ready for ray casting."""

    vertices: np.ndarray
    triangles: np.ndarray
    reflectivity: np.ndarray
    object_ids: np.ndarray
    classes: dict[int, str]
    scatter: np.ndarray

    def __len__(self) -> int:
        return len(self.triangles)


class MeshBuilder:
    """Gathers triangles with a reflectivity and an object id each; objects are numbered from 1."""

    def __init__(self, rng: np.random.Generator, texture: float = 0.08):
        self.rng = rng
        self.texture = texture
        self._vertices: list[np.ndarray] = []
        self._triangles: list[np.ndarray] = []
        self._reflectivity: list[np.ndarray] = []
        self._ids: list[np.ndarray] = []
        self._scatter: list[np.ndarray] = []
        self._count = 0
        self.classes: dict[int, str] = {}

    def new_object(self, kind: str) -> int:
        object_id = len(self.classes) + 1
        self.classes[object_id] = kind
        return object_id

    def add(self, mesh: tuple[np.ndarray, np.ndarray], reflectivity, object_id: int, scatter: float = 0.0) -> None:
        """Add one mesh; `reflectivity` is a scalar or one value per triangle, varied per triangle by
        `texture` (relative) so no surface has a single value; `scatter` see `Mesh`."""
        vertices, triangles = mesh
        n = len(triangles)
        refl = np.broadcast_to(np.asarray(reflectivity, np.float64), (n,))
        refl = refl * (1.0 + self.texture * self.rng.standard_normal(n))
        self._vertices.append(vertices)
        self._triangles.append(triangles + self._count)
        self._reflectivity.append(np.clip(refl, 0.0, 1.0))
        self._ids.append(np.full(n, object_id, np.int32))
        self._scatter.append(np.full(n, scatter, np.float32))
        self._count += len(vertices)

    def build(self) -> Mesh:
        return Mesh(np.concatenate(self._vertices).astype(np.float32),
                    np.concatenate(self._triangles).astype(np.uint32),
                    np.concatenate(self._reflectivity).astype(np.float32),
                    np.concatenate(self._ids), dict(self.classes), np.concatenate(self._scatter))
