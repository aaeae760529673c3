"""Ray casting geometry, checked against independent computations (shapely, plain geometry)."""

from __future__ import annotations

import numpy as np
from shapely.geometry import Point, Polygon

from latcoop.data.world.boxes import corners
from latcoop.data.world.config import LidarConfig
from latcoop.data.world.lidar import GROUND, cast, point_counts

LIDAR = LidarConfig(channels=16, azimuth_step=1.0, max_range=60.0, range_noise=0.0)


def test_points_on_boxes_lie_on_their_surface():
    boxes = np.array([[12.0, 3.0, 4.6, 1.9, 0.4, 1.6], [-8.0, -6.0, 4.0, 2.0, 2.2, 1.5], [0.0, 25.0, 20.0, 8.0, 0.0, 10.0]])
    sweep = cast(np.array([0.0, 0.0, 2.0]), 0.3, boxes, LIDAR, rng=None)
    assert (point_counts(sweep, 3) > 0).all()
    for b, box in enumerate(boxes):
        footprint = Polygon(corners(box[:5]))
        pts = sweep.points[sweep.hit == b].astype(np.float64)
        for x, y, z in pts:
            # on the surface: on a side wall (footprint boundary) with 0 <= z <= h, or on the roof
            on_wall = footprint.exterior.distance(Point(x, y)) < 1e-3 and -1e-3 <= z <= box[5] + 1e-3
            on_roof = abs(z - box[5]) < 1e-3 and footprint.buffer(1e-3).contains(Point(x, y))
            assert on_wall or on_roof, (b, x, y, z)


def test_ground_points_are_on_the_ground_and_in_range():
    sweep = cast(np.array([5.0, -3.0, 2.0]), 0.0, np.zeros((0, 6)), LIDAR, rng=None)
    ground = sweep.points[sweep.hit == GROUND]
    assert len(ground) == len(sweep.points) > 0
    assert np.abs(ground[:, 2]).max() < 1e-4
    dist = np.linalg.norm(sweep.points - np.array([5.0, -3.0, 2.0], dtype=np.float32), axis=1)
    assert dist.max() <= LIDAR.max_range + 1e-3


def test_car_hidden_behind_building_gets_no_points():
    building = [15.0, 0.0, 6.0, 20.0, 0.0, 12.0]  # x in [12, 18], y in [-10, 10]
    hidden = [25.0, 0.0, 4.5, 1.9, 0.0, 1.6]  # behind it, well inside its shadow
    visible = [8.0, 14.0, 4.5, 1.9, 0.3, 1.6]  # off to the side, in the open
    sweep = cast(np.array([0.0, 0.0, 2.0]), 0.0, np.array([building, hidden, visible]), LIDAR, rng=None)
    counts = point_counts(sweep, 3)
    assert counts[0] > 0 and counts[2] > 0
    assert counts[1] == 0
    # and without the building the same car is seen: the occlusion comes from geometry
    alone = cast(np.array([0.0, 0.0, 2.0]), 0.0, np.array([hidden]), LIDAR, rng=None)
    assert point_counts(alone, 1)[0] > 0


def test_range_noise_is_small_and_seeded():
    box = np.array([[10.0, 0.0, 4.0, 2.0, 0.0, 1.5]])
    cfg = LidarConfig(channels=16, azimuth_step=1.0, range_noise=0.02)
    a = cast(np.zeros(3) + [0, 0, 2.0], 0.0, box, cfg, np.random.default_rng(1))
    b = cast(np.zeros(3) + [0, 0, 2.0], 0.0, box, cfg, np.random.default_rng(1))
    exact = cast(np.zeros(3) + [0, 0, 2.0], 0.0, box, cfg, None)
    assert np.array_equal(a.points, b.points)
    err = np.linalg.norm(a.points - exact.points, axis=1)
    assert 0.005 < err.mean() < 0.05
