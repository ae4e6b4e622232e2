"""Casting one sweep of a `Sensor` into a scene with Open3D's `RaycastingScene`.

Static geometry is one raycasting scene built once; moving cars are placed for the sweep's time in a
second, small scene and the nearer hit wins. Per return it keeps the object id and the noise-free hit
point in that object's own frame (the world for static objects), which give exact correspondences.
With one sensor pose per column (its firing time within the sweep), each column is cast from where the
sensor was then and reported in that column's sensor frame, as a raw sweep is (not de-skewed). Returns
on scattering surfaces (foliage, `Mesh.scatter`) come from an exponentially distributed depth inside,
and their exact point is that depth's: a new one each sweep, so foliage has few exact correspondences.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d

from datamodules.scans.sensor import Sensor
from datamodules.scans.synthetic.meshes import Mesh


def raycasting_scene(vertices: np.ndarray, triangles: np.ndarray) -> o3d.t.geometry.RaycastingScene:
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(np.ascontiguousarray(vertices, np.float32)),
                        o3d.core.Tensor(np.ascontiguousarray(triangles, np.uint32)))
    return scene


@dataclass
class Sweep:
    """The returns of one sweep: points in the sensor frame, intensity, object ids, exact surface points."""

    points: np.ndarray
    intensity: np.ndarray
    object_ids: np.ndarray
    surface: np.ndarray


class LidarSimulator:
    """Casts sweeps of `sensor` into a static mesh plus moving meshes."""

    def __init__(self, sensor: Sensor, static: Mesh, movers: list[tuple[Mesh, int]]):
        """`movers`: each mover's mesh (own frame) with the object id it reports."""
        self.sensor = sensor
        self.static = static
        self.static_scene = raycasting_scene(static.vertices, static.triangles)
        self.movers = movers
        if movers:
            self._mover_reflectivity = np.concatenate([m.reflectivity for m, _ in movers])
            self._mover_owner = np.concatenate([np.full(len(m), k) for k, (m, _) in enumerate(movers)])
            self._mover_ids = np.array([object_id for _, object_id in movers], np.int32)
        self.gains = sensor.laser_gains().astype(np.float32)

    def sweep(self, pose: np.ndarray, mover_poses: list[np.ndarray], rng: np.random.Generator) -> Sweep:
        """One sweep from sensor pose `pose` (sensor->world; or (columns, 4, 4), one per column), with
        each mover at its given pose."""
        s = self.sensor
        dirs = s.directions(rng.uniform(0.0, s.azimuth_step_deg)).reshape(-1, 3)
        laser = np.repeat(np.arange(s.lasers), s.columns)
        if pose.ndim == 3:  # one pose per column; rays are laser-major, so reshape to (lasers, columns)
            dirs_world = np.einsum("cij,lcj->lci", pose[:, :3, :3], dirs.reshape(s.lasers, s.columns, 3))
            dirs_world = dirs_world.reshape(-1, 3)
            origins = np.broadcast_to(pose[None, :, :3, 3], (s.lasers, s.columns, 3)).reshape(-1, 3)
        else:
            dirs_world = dirs @ pose[:3, :3].T
            origins = np.broadcast_to(pose[:3, 3], dirs.shape)
        rays = np.empty((len(dirs), 6), np.float32)
        rays[:, :3] = origins
        rays[:, 3:] = dirs_world
        hit = self.static_scene.cast_rays(o3d.core.Tensor(rays))
        t = hit["t_hit"].numpy()
        prim = hit["primitive_ids"].numpy().astype(np.int64)
        normals = hit["primitive_normals"].numpy()
        valid = np.isfinite(t)
        refl = np.zeros(len(t), np.float32)
        ids = np.zeros(len(t), np.int32)
        refl[valid] = self.static.reflectivity[prim[valid]]
        ids[valid] = self.static.object_ids[prim[valid]]
        scatter = np.zeros(len(t), np.float32)
        scatter[valid] = self.static.scatter[prim[valid]]
        mover_index = np.full(len(t), -1)
        if self.movers:
            self._cast_movers(rays, mover_poses, t, normals, refl, ids, mover_index)
            scatter[mover_index >= 0] = 0.0
        scattered = scatter > 0
        t[scattered] += rng.exponential(scatter[scattered]).astype(np.float32)
        keep = np.isfinite(t) & (t > s.min_range) & (t < s.max_range)
        cos_inc = np.abs(np.einsum("ij,ij->i", dirs_world, normals))
        p_drop = (s.dropout + s.dark_dropout * np.clip(1.0 - refl / s.dark_reflectivity, 0.0, 1.0)
                  + s.grazing_dropout * np.clip(1.0 - cos_inc / s.grazing_cos, 0.0, 1.0))
        keep &= rng.uniform(size=len(t)) >= p_drop
        t, cos_inc, refl = t[keep], cos_inc[keep], refl[keep]
        rng_noisy = t + s.range_noise * rng.standard_normal(len(t)).astype(np.float32)
        intensity = (self.gains[laser[keep]] * refl * (s.ambient + (1.0 - s.ambient) * cos_inc)
                     * np.exp(-t / s.attenuation) + s.intensity_noise * rng.standard_normal(len(t)))
        intensity = np.round(np.clip(intensity, 0.0, 1.0) / s.intensity_step) * s.intensity_step
        surface = origins[keep] + dirs_world[keep] * t[:, None].astype(np.float64)
        movers = mover_index[keep]
        for k in np.unique(movers[movers >= 0]):
            sel = movers == k
            inv = np.linalg.inv(mover_poses[k])
            surface[sel] = surface[sel] @ inv[:3, :3].T + inv[:3, 3]
        return Sweep(points=(dirs[keep] * rng_noisy[:, None]).astype(np.float32),
                     intensity=intensity.astype(np.float32), object_ids=ids[keep], surface=surface)

    def _cast_movers(self, rays, mover_poses, t, normals, refl, ids, mover_index) -> None:
        """Cast `rays` against the movers at their poses; overwrite the static hit where a mover is nearer."""
        vertices, triangles, count = [], [], 0
        for (mesh, _), pose in zip(self.movers, mover_poses):
            vertices.append(mesh.vertices @ pose[:3, :3].T.astype(np.float32) + pose[:3, 3].astype(np.float32))
            triangles.append(mesh.triangles + count)
            count += len(mesh.vertices)
        hit = raycasting_scene(np.concatenate(vertices), np.concatenate(triangles)).cast_rays(o3d.core.Tensor(rays))
        t_dyn = hit["t_hit"].numpy()
        nearer = np.isfinite(t_dyn) & (t_dyn < t)
        if not nearer.any():
            return
        prim = hit["primitive_ids"].numpy().astype(np.int64)[nearer]
        owner = self._mover_owner[prim]
        t[nearer] = t_dyn[nearer]
        normals[nearer] = hit["primitive_normals"].numpy()[nearer]
        refl[nearer] = self._mover_reflectivity[prim]
        ids[nearer] = self._mover_ids[owner]
        mover_index[nearer] = owner
