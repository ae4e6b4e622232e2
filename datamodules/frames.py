"""Patch orientations: the horizontal depth axis of each keypoint's patch (up is always the sensor's z).

- `view`: the bearing from the sensor to the keypoint. Turning the scan about the sensor's z axis leaves
  patches unchanged, but the same surface seen from another sensor position is seen along another bearing,
  so its patch turns with it.
- `sensor`: the sensor's x axis; patches turn with the sensor's heading.
- `scene`: one direction for the whole scan, its dominant wall direction: the peak of the histogram of the
  horizontal wall normals' azimuths modulo a quarter turn (streets and buildings are mostly laid out at right
  angles, so both wall families vote for one peak), of the four the one nearest the sensor's x axis. Patches
  turn with the scene, not with the bearing nor with the heading: scans of one drive share the frame as the
  sensor frame's do, and a scan turned by any yaw gets the same patches at one of four quarter turns
  (`quarter_turns`: registration tries all four). Where the scan shows no dominant direction (fewer than
  `MIN_WALLS` wall normals or under `MIN_PEAK_SHARE` of them within `PEAK_WINDOW` of the peak: open fields,
  woods) the sensor's x axis stands in.
- `surface`: the local surface's own horizontal direction, so the patch depends neither on the bearing nor
  on the heading: minus the mean horizontal component of the surface normals within half a cube of the
  keypoint, normals pointing to the side the sensor sees. Every sensor that sees a wall sees the same side
  of it, so the sign is the same from every viewpoint; walls, facades, car sides, fences and kerbs get a
  frame of their own. Where that mean is short (under `MIN_COHERENCE` of a unit normal: flat ground,
  whose normals are vertical; tree crowns and clutter, whose normals cancel) or rests on fewer than
  `MIN_NORMALS` normals, the frame is undefined and the keypoint falls back to `view`. Normals (Open3D,
  oriented towards the sensor) are estimated on the scan thinned to voxels of `cube_size / 8`
  (`NORMAL_VOXEL`), so every part of the scan weighs by its area, not by how densely the sensor sampled
  it, and normals average over the sensor's ring spacing. How well frames agree across viewpoints:
  docs/results.md, "Wide baselines and the patch frame".
"""
from __future__ import annotations

import numpy as np
import open3d as o3d

FRAMES = ("view", "sensor", "surface", "scene")
MIN_COHERENCE = 0.5  # mean horizontal normal length below which the surface frame is undefined
NORMAL_VOXEL = 1 / 8  # of the cube edge: the thinning before normals are estimated
MIN_NORMALS = 5  # fewer normals near a keypoint leave its surface frame undefined
NEIGHBOURS = 64  # normals averaged per keypoint (the nearest within half a cube)
WALL_NORMAL = 0.9  # horizontal length from which a normal votes for the scene frame (within 26 deg of level)
MIN_WALLS = 200  # fewer wall normals leave the scene frame undefined
PEAK_BINS = 360  # histogram bins over a quarter turn of azimuth (0.25 deg each)
PEAK_SPREAD = 2.0  # deg: the histogram's Gaussian smoothing, about the noise of a wall normal's azimuth
PEAK_WINDOW = 5.0  # deg either side of the peak: the votes its direction is averaged from
MIN_PEAK_SHARE = 0.25  # share of the votes within the window below which the scene frame is undefined


def view_directions(keypoints: np.ndarray) -> np.ndarray:
    """(K, 2) unit horizontal bearings from the sensor to the keypoints (x where a keypoint is on the z axis)."""
    xy = np.asarray(keypoints, np.float64)[:, :2]
    norm = np.linalg.norm(xy, axis=1, keepdims=True)
    return np.where(norm > 1e-9, xy / np.maximum(norm, 1e-9), np.array([1.0, 0.0]))


def quarter_turns(directions: np.ndarray, turns: int) -> np.ndarray:
    """(K, 2) horizontal directions turned by `turns` quarter turns counter-clockwise about z."""
    turn = np.linalg.matrix_power(np.array([[0.0, -1.0], [1.0, 0.0]]), turns % 4)
    return np.asarray(directions, np.float64) @ turn.T


def surface_normals(points: np.ndarray, voxel: float) -> tuple[np.ndarray, np.ndarray]:
    """Points of the scan thinned to `voxel` and their unit normals, oriented towards the sensor (origin)."""
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, np.float64)))
    cloud = cloud.voxel_down_sample(voxel)
    cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=3 * voxel, max_nn=30))
    cloud.orient_normals_towards_camera_location(np.zeros(3))
    return np.asarray(cloud.points), np.asarray(cloud.normals)


def surface_directions(points: np.ndarray, normals: np.ndarray, keypoints: np.ndarray, radius: float
                       ) -> tuple[np.ndarray, np.ndarray]:
    """(K, 2) unit depth directions of the surface frame and (K,) whether each is defined (else the view
    bearing stands in), from `points` with `normals` (`surface_normals`) within `radius` of each keypoint."""
    keypoints = np.asarray(keypoints, np.float64).reshape(-1, 3)
    directions, defined = view_directions(keypoints), np.zeros(len(keypoints), bool)
    if len(points) == 0 or len(keypoints) == 0:
        return directions, defined
    nns = o3d.core.nns.NearestNeighborSearch(o3d.core.Tensor(np.ascontiguousarray(points, np.float64)))
    nns.hybrid_index(radius)
    index, _, count = nns.hybrid_search(o3d.core.Tensor(keypoints), radius, NEIGHBOURS)
    index, count = index.numpy(), count.numpy()
    horizontal = np.where((index >= 0)[..., None], normals[np.maximum(index, 0), :2], 0.0).sum(axis=1)
    length = np.linalg.norm(horizontal, axis=1)
    defined = (length >= MIN_COHERENCE * np.maximum(count, 1)) & (count >= MIN_NORMALS)
    directions[defined] = -horizontal[defined] / length[defined, None]  # looking into the surface
    return directions, defined


def scene_direction(normals: np.ndarray) -> tuple[np.ndarray, bool]:
    """(2,) the scene frame's unit depth direction from a scan's `normals` (`surface_normals`), and whether it is
    defined (else the sensor's x axis)."""
    horizontal = np.asarray(normals, np.float64)[:, :2]
    horizontal = horizontal[np.linalg.norm(horizontal, axis=1) >= WALL_NORMAL]
    if len(horizontal) < MIN_WALLS:
        return np.array([1.0, 0.0]), False
    # Four times the azimuth folds the four directions of a right-angled layout onto one angle of a full turn.
    folded = np.mod(4 * np.arctan2(horizontal[:, 1], horizontal[:, 0]), 2 * np.pi)
    bins = np.minimum((folded / (2 * np.pi) * PEAK_BINS).astype(np.int64), PEAK_BINS - 1)
    offset = (np.arange(PEAK_BINS) + PEAK_BINS // 2) % PEAK_BINS - PEAK_BINS // 2  # bins from bin 0, signed
    kernel = np.exp(-0.5 * (offset * 90.0 / PEAK_BINS / PEAK_SPREAD) ** 2)
    smoothed = np.fft.irfft(np.fft.rfft(np.bincount(bins, minlength=PEAK_BINS)) * np.fft.rfft(kernel), PEAK_BINS)
    peak = (np.argmax(smoothed) + 0.5) * 2 * np.pi / PEAK_BINS
    near = np.abs(np.angle(np.exp(1j * (folded - peak)))) <= np.deg2rad(4 * PEAK_WINDOW)
    if near.mean() < MIN_PEAK_SHARE:
        return np.array([1.0, 0.0]), False
    azimuth = np.angle(np.exp(1j * folded[near]).mean()) / 4  # in (-45, 45] deg: the one nearest x
    return np.array([np.cos(azimuth), np.sin(azimuth)]), True
