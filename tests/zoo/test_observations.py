import numpy as np

from zoo.evaluation.observations import on_horizontal_surface


def test_points_on_road_and_roof_are_horizontal_and_on_a_wall_or_ramp_are_not():
    # A road at z = -1.7, a wall at x = 12, a 45-degree ramp and a flat roof at 3 m, 5 cm spacing, sensor frame.
    u, v = np.meshgrid(np.arange(0, 4, 0.05), np.arange(-2, 2, 0.05))
    u, v = u.ravel(), v.ravel()
    road = np.stack([4 + u, v, np.full_like(u, -1.7)], 1)
    wall = np.stack([np.full_like(u, 12.0), v, -1.5 + u], 1)
    ramp = np.stack([-6 - u, v, -1.7 + u], 1)
    roof = np.stack([-4 + u, 8 + v, np.full_like(u, 3.0)], 1)
    points = np.concatenate([road, wall, ramp, roof])
    n = len(u)
    centre = np.flatnonzero((np.abs(u - 2) < 0.5) & (np.abs(v) < 0.5))  # away from the edges of each surface
    index = np.concatenate([centre + k * n for k in range(4)])
    flat = on_horizontal_surface(points, index, normal_radius=0.3, min_up=0.9)
    assert flat.reshape(4, -1).all(1).tolist() == [True, False, False, True]
    # a looser bound takes the 45-degree ramp (|n . z| = 0.71) in, the wall still not
    assert on_horizontal_surface(points, index, 0.3, min_up=0.6).reshape(4, -1).all(1).tolist() == [True, False, True, True]
