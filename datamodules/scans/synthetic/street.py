"""Procedural street scenes: a straight street along +x with everything a city drive passes.

Road (asphalt tiles of varying reflectivity, high-reflectivity lane markings and crosswalks), curbs,
paved sidewalks, building facades with recessed windows and doors, walls, fences, parked cars of varied
shape (dark glass, bright licence plates), street lights, signs, trees and bushes, and cars that drive in
the oncoming lane. Every object gets its own id; all sizes are drawn from the seeded generator.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from datamodules.scans.synthetic.meshes import Mesh, MeshBuilder, blob, box, cylinder, tiles, yaw_matrix

GLASS = 0.05
PLATE = 0.95
MARKING = 0.85


@dataclass(frozen=True)
class StreetParams:
    """Ranges the scene generator draws from (config key `scene`)."""

    road_half_width: tuple[float, float] = (3.5, 7.0)
    sidewalk_width: tuple[float, float] = (2.0, 5.0)
    curb_height: tuple[float, float] = (0.10, 0.18)
    building_height: tuple[float, float] = (5.0, 22.0)
    building_share: float = 0.65
    parked_car_share: float = 0.55
    tree_spacing: tuple[float, float] = (8.0, 20.0)
    light_spacing: tuple[float, float] = (20.0, 35.0)
    moving_cars: int = 2
    margin: float = 60.0
    foliage_scatter: float = 0.0


@dataclass(frozen=True)
class Mover:
    """A car driving at constant velocity; its mesh is in its own frame (base centre at the origin)."""

    mesh: Mesh
    start: np.ndarray
    yaw: float
    speed: float

    def pose(self, time: float) -> np.ndarray:
        pose = np.eye(4)
        pose[:3, :3] = yaw_matrix(self.yaw)
        pose[:3, 3] = self.start + self.speed * time * np.array([np.cos(self.yaw), np.sin(self.yaw), 0.0])
        return pose


@dataclass(frozen=True)
class Street:
    """The static scene, the moving cars, and the road geometry the trajectory needs."""

    static: Mesh
    movers: list[Mover]
    half_width: float


def build_street(length: float, params: StreetParams, rng: np.random.Generator) -> Street:
    """A street covering x in [-margin, length + margin]."""
    b = MeshBuilder(rng)
    x0, x1 = -params.margin, length + params.margin
    w = rng.uniform(*params.road_half_width)
    _road(b, x0, x1, w, rng)
    for side in (-1.0, 1.0):
        curb = rng.uniform(*params.curb_height)
        walk = rng.uniform(*params.sidewalk_width)
        _sidewalk(b, x0, x1, w, curb, walk, side, rng)
        _frontage(b, x0, x1, w + 0.2 + walk, side, params, rng)
        _street_furniture(b, x0, x1, w + 0.2, curb, side, params, rng)
        _parked_cars(b, x0, x1, w, side, params, rng)
    movers = [_mover(x0, x1, w, rng) for _ in range(params.moving_cars)]
    return Street(b.build(), movers, w)


def _road(b: MeshBuilder, x0: float, x1: float, w: float, rng: np.random.Generator) -> None:
    road = b.new_object("road")
    mesh = tiles(x0, x1, -w, w, 0.0, 1.0)
    patches = rng.uniform(0.08, 0.22, len(mesh[1]) // 2)
    b.add(mesh, np.repeat(patches, 2), road)
    markings = b.new_object("marking")
    for y in (-w + 0.3, w - 0.3):  # solid edge lines
        b.add(tiles(x0, x1, y - 0.075, y + 0.075, 0.01, 1e3), MARKING, markings)
    dash, gap = rng.uniform(2.5, 4.0), rng.uniform(5.0, 9.0)
    for x in np.arange(x0, x1 - dash, dash + gap):  # dashed centre line
        b.add(tiles(x, x + dash, -0.075, 0.075, 0.01, 1e3), MARKING, markings)
    for x in rng.uniform(x0, x1, rng.integers(1, 3)):  # crosswalks
        for y in np.arange(-w + 0.6, w - 0.6, 1.0):
            b.add(tiles(x, x + 3.0, y, y + 0.5, 0.01, 1e3), MARKING * rng.uniform(0.8, 1.0), markings)


def _sidewalk(b: MeshBuilder, x0: float, x1: float, w: float, curb: float, walk: float, side: float,
              rng: np.random.Generator) -> None:
    b.add(box((x1 - x0, 0.2, curb), ((x0 + x1) / 2, side * (w + 0.1), 0.0)), rng.uniform(0.25, 0.45),
          b.new_object("curb"))
    inner, outer = sorted((side * (w + 0.2), side * (w + 0.2 + walk)))
    mesh = tiles(x0, x1, inner, outer, curb, 0.5)
    b.add(mesh, np.repeat(rng.uniform(0.25, 0.4, len(mesh[1]) // 2), 2), b.new_object("sidewalk"))
    inner, outer = sorted((side * (w + 0.2 + walk), side * (w + 70.0)))
    mesh = tiles(x0, x1, inner, outer, 0.0, 5.0)
    b.add(mesh, np.repeat(rng.uniform(0.2, 0.45, len(mesh[1]) // 2), 2), b.new_object("ground"))


def _frontage(b: MeshBuilder, x0: float, x1: float, y: float, side: float, params: StreetParams,
              rng: np.random.Generator) -> None:
    """Buildings, walls, fences and open lots along the back of the sidewalk."""
    x = x0
    while x < x1:
        width = rng.uniform(8.0, 30.0)
        kind = rng.uniform()
        if kind < params.building_share:
            _building(b, x, width, y + rng.uniform(0.0, 2.0), side, params, rng)
        elif kind < params.building_share + 0.15:
            height = rng.uniform(1.0, 2.5)
            b.add(box((width, 0.25, height), (x + width / 2, side * (y + 0.3), 0.0)), rng.uniform(0.2, 0.5),
                  b.new_object("wall"))
            _trees(b, x, x + width, y + 3.0, side, (6.0, 12.0), params.foliage_scatter, rng)
        elif kind < params.building_share + 0.28:
            _fence(b, x, width, y + 0.3, side, rng)
            _bushes(b, x, x + width, y + 2.0, side, params.foliage_scatter, rng)
        else:
            _bushes(b, x, x + width, y + 1.0, side, params.foliage_scatter, rng)
            _trees(b, x, x + width, y + 5.0, side, (5.0, 10.0), params.foliage_scatter, rng)
        x += width + (rng.uniform(2.0, 8.0) if rng.uniform() < 0.3 else 0.0)


def _building(b: MeshBuilder, x: float, width: float, y: float, side: float, params: StreetParams,
              rng: np.random.Generator) -> None:
    """A block whose facade has recessed windows (glass), doors and a plinth."""
    obj = b.new_object("building")
    height = rng.uniform(*params.building_height)
    depth, recess = rng.uniform(8.0, 15.0), rng.uniform(0.15, 0.4)
    wall = rng.uniform(0.2, 0.6)
    cx = x + width / 2
    core = box((width, depth, height), (cx, side * (y + recess + depth / 2), 0.0))
    front = [4, 5] if side > 0 else [8, 9]  # the core's road-facing face is the windows' glass
    refl = np.full(12, wall)
    refl[front] = GLASS
    b.add(core, refl, obj)
    floor_h = rng.uniform(2.8, 3.6)
    floors = max(1, int(height // floor_h))
    win_w, win_h, sill = rng.uniform(0.8, 1.6), rng.uniform(1.2, 1.8), rng.uniform(0.7, 1.0)
    columns = max(1, int(width // (2.0 * win_w)))
    pillar = (width - columns * win_w) / (columns + 1)
    ym = side * (y + recess / 2)
    for i in range(columns + 1):  # full-height pillars between window columns
        px = x + pillar / 2 + i * (pillar + win_w)
        b.add(box((pillar, recess, height), (px, ym, 0.0)), wall, obj)
    col_x = x + pillar + win_w / 2 + np.arange(columns) * (pillar + win_w)
    doors = rng.uniform(size=columns) < 0.25
    for f in range(floors):
        z = f * floor_h
        top = min(height, (f + 1) * floor_h)
        b.add(box((width, recess, max(top - (z + sill + win_h), 0.05)), (cx, ym, z + sill + win_h)), wall, obj)
        if f == 0:
            plinth = wall * rng.uniform(0.6, 1.2)
            for cxi, door in zip(col_x, doors):
                if door:  # a door: recess from the ground, a panel inside
                    b.add(box((win_w * 0.9, 0.05, sill + win_h), (cxi, side * (y + recess * 0.8), 0.0)),
                          rng.uniform(0.1, 0.5), obj)
                else:
                    b.add(box((win_w, recess, sill), (cxi, ym, 0.0)), plinth, obj)
        else:
            b.add(box((width, recess, sill), (cx, ym, z)), wall, obj)


def _fence(b: MeshBuilder, x: float, width: float, y: float, side: float, rng: np.random.Generator) -> None:
    obj = b.new_object("fence")
    height, refl = rng.uniform(1.0, 1.6), rng.uniform(0.4, 0.7)
    for px in np.arange(x, x + width, rng.uniform(1.8, 2.6)):
        b.add(box((0.08, 0.08, height), (px, side * y, 0.0)), refl, obj)
    for z in (0.3, height - 0.1):
        b.add(box((width, 0.04, 0.06), (x + width / 2, side * y, z)), refl, obj)


def _trees(b: MeshBuilder, x0: float, x1: float, y: float, side: float, spacing: tuple[float, float],
           scatter: float, rng: np.random.Generator) -> None:
    x = x0 + rng.uniform(0.0, spacing[0])
    while x < x1:
        obj = b.new_object("tree")
        trunk, r = rng.uniform(1.8, 3.5), rng.uniform(0.12, 0.3)
        base = (x, side * (y + rng.uniform(-0.3, 0.3)), 0.0)
        b.add(cylinder(r, trunk, base, 8), rng.uniform(0.25, 0.4), obj)
        crown = rng.uniform(1.2, 2.8)
        radius = (crown, crown * rng.uniform(0.8, 1.2), rng.uniform(1.2, 2.5))
        b.add(blob(radius, (base[0], base[1], trunk + 0.7 * radius[2]), rng, 0.2), rng.uniform(0.4, 0.6), obj,
              scatter)
        x += rng.uniform(*spacing)


def _bushes(b: MeshBuilder, x0: float, x1: float, y: float, side: float, scatter: float,
            rng: np.random.Generator) -> None:
    for x in rng.uniform(x0, x1, rng.integers(1, 4)):
        radius = (rng.uniform(0.5, 1.2), rng.uniform(0.5, 1.2), rng.uniform(0.4, 0.9))
        b.add(blob(radius, (x, side * (y + rng.uniform(0.0, 1.0)), radius[2] * 0.6), rng, 0.25),
              rng.uniform(0.4, 0.6), b.new_object("bush"), scatter / 2)


def _street_furniture(b: MeshBuilder, x0: float, x1: float, y: float, curb: float, side: float,
                      params: StreetParams, rng: np.random.Generator) -> None:
    """Street lights and signs near the curb, and trees along the sidewalk."""
    x = x0 + rng.uniform(0.0, params.light_spacing[0])
    while x < x1:
        obj = b.new_object("pole")
        height, refl = rng.uniform(6.0, 9.0), rng.uniform(0.35, 0.5)
        b.add(cylinder(rng.uniform(0.08, 0.14), height, (x, side * (y + 0.5), curb), 10), refl, obj)
        b.add(box((0.15, 1.8, 0.12), (x, side * (y - 0.4), curb + height - 0.2)), refl, obj)
        if rng.uniform() < 0.5:
            sign = b.new_object("sign")
            sx, pole_h = x + rng.uniform(3.0, 8.0), rng.uniform(2.2, 3.0)
            b.add(cylinder(0.04, pole_h, (sx, side * (y + 0.4), curb), 8), refl, sign)
            size = rng.uniform(0.5, 0.9)
            b.add(box((0.04, size, size), (sx - 0.06, side * (y + 0.4), curb + pole_h)), PLATE, sign)
        x += rng.uniform(*params.light_spacing)
    _trees(b, x0, x1, y + 1.2, side, params.tree_spacing, params.foliage_scatter, rng)


def _car(b: MeshBuilder, obj: int, rng: np.random.Generator, base=(0.0, 0.0, 0.0), yaw: float = 0.0) -> None:
    """A car or van of random shape: body, glass cabin with painted roof, wheels and licence plates."""
    rot = yaw_matrix(yaw)
    base = np.asarray(base, np.float64)

    def place(mesh):
        return mesh[0] @ rot.T + base, mesh[1]

    van = rng.uniform() < 0.15
    length = rng.uniform(4.8, 6.0) if van else rng.uniform(3.6, 5.0)
    width = rng.uniform(1.65, 1.95)
    clearance, body_h = 0.25, rng.uniform(0.55, 0.8)
    paint = rng.uniform(0.05, 0.8)
    b.add(place(box((length, width, body_h), (0.0, 0.0, clearance))), paint, obj)
    cabin_len = length * (rng.uniform(0.75, 0.85) if van else rng.uniform(0.45, 0.6))
    cabin_h = rng.uniform(0.9, 1.4) if van else rng.uniform(0.45, 0.6)
    cabin_x = -length / 2 + cabin_len / 2 + rng.uniform(0.0, length - cabin_len) * (0.2 if van else 0.6)
    b.add(place(box((cabin_len, width * 0.9, cabin_h), (cabin_x, 0.0, clearance + body_h))), GLASS, obj)
    b.add(place(box((cabin_len * 0.95, width * 0.88, 0.04), (cabin_x, 0.0, clearance + body_h + cabin_h))),
          paint, obj)
    wheel_r = rng.uniform(0.3, 0.36)
    for wx in (-length / 2 + 0.8, length / 2 - 0.8):
        for wy in (-width / 2, width / 2):
            v, t = cylinder(wheel_r, 0.2, (0.0, 0.0, -0.1), 10)
            v = v @ np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]]).T + [wx, wy, wheel_r]
            b.add(place((v, t)), 0.05, obj)
    for px in (-length / 2 - 0.01, length / 2 + 0.01):
        b.add(place(box((0.02, 0.52, 0.12), (px, 0.0, clearance + 0.15))), PLATE, obj)


def _parked_cars(b: MeshBuilder, x0: float, x1: float, w: float, side: float, params: StreetParams,
                 rng: np.random.Generator) -> None:
    for x in np.arange(x0, x1, 6.5):
        if rng.uniform() < params.parked_car_share:
            yaw = (0.0 if rng.uniform() < 0.5 else np.pi) + rng.uniform(-0.05, 0.05)
            _car(b, b.new_object("car"), rng, (x + rng.uniform(-0.5, 0.5), side * (w - 1.1), 0.0), yaw)


def _mover(x0: float, x1: float, w: float, rng: np.random.Generator) -> Mover:
    """A car in the oncoming lane, driving towards -x."""
    b = MeshBuilder(rng)
    _car(b, b.new_object("moving_car"), rng)
    start = np.array([rng.uniform(x0 + 20.0, x1), w / 2, 0.0])
    return Mover(b.build(), start, np.pi, rng.uniform(4.0, 12.0))
