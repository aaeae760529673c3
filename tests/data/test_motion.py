"""Motion masks: cells a moving car covers at t or t - tau, checked against shapely footprints."""

import numpy as np
from shapely.geometry import Point, Polygon

from latcoop.data.motion import FORWARD_MARGIN, MARGIN, MIN_MOVE, forward_motion, motion_flow, motion_mask
from latcoop.data.world.boxes import corners, to_frame
from latcoop.data.world.config import GridConfig

GRID = GridConfig(range=16.0, cell=1.0)


def _cars() -> np.ndarray:
    """Three cars over 6 frames: one drives along x at 2 m/frame, one is parked, one creeps 0.1 m/frame."""
    t = np.arange(6, dtype=np.float64)
    driving = np.stack([-8 + 2 * t, np.full(6, 3.0), np.full(6, 4.5), np.full(6, 2.0), np.full(6, 0.3)], 1)
    parked = np.tile([5.0, -6.0, 4.0, 1.8, 1.2], (6, 1))
    creeping = np.stack([np.full(6, -3.0), -10 + 0.1 * t, np.full(6, 4.0), np.full(6, 1.8), np.full(6, np.pi / 2)], 1)
    return np.stack([driving, parked, creeping], 1)  # [T, N, 5]


def test_mask_matches_shapely_footprints_of_cars_that_moved():
    boxes = _cars()
    ego_pose = np.array([1.0, -1.0, 0.4])
    t, tau = 5, np.array([0, 1, 4])
    mask = motion_mask(boxes[t - tau], boxes[t], ego_pose, GRID)
    assert mask.shape == (3, 32, 32) and not mask[0].any()  # tau = 0: nothing moved
    centres = (np.arange(32) + 0.5) * GRID.cell - GRID.range
    for j, lag in enumerate(tau):
        expected = np.zeros((32, 32), dtype=bool)
        for n in range(boxes.shape[1]):
            if np.linalg.norm(boxes[t, n, :2] - boxes[t - lag, n, :2]) < MIN_MOVE:
                continue  # the parked and the creeping car never count
            for frame in (t, t - lag):
                local = to_frame(boxes[frame, n], ego_pose)
                grown = local.copy()
                grown[2:4] += 2 * MARGIN
                poly = Polygon(corners(grown))
                for r, y in enumerate(centres):
                    for c, x in enumerate(centres):
                        expected[r, c] |= poly.buffer(1e-9).contains(Point(x, y))
        assert expected.sum() > 0 or lag == 0
        assert np.array_equal(mask[j], expected), j
    # the longer the latency, the more ground the driving car covered
    assert mask[2].sum() > mask[1].sum()


def test_flow_moves_each_covered_cell_rigidly_into_the_earlier_footprint():
    boxes = _cars()
    # the driving car also turns, 0.1 rad per frame, so the flow is a rigid motion, not a shift
    boxes[:, 0, 4] = 0.3 + 0.1 * np.arange(6)
    ego_pose = np.array([1.0, -1.0, 0.4])
    t, tau = 5, np.array([0, 3])
    flow = motion_flow(boxes[t - tau], boxes[t], ego_pose, GRID)
    assert flow.shape == (2, 3, 32, 32) and flow.dtype == np.float32
    assert (flow[0, :2] == 0).all() and (flow[0, 2] == 1).all()  # tau = 0: nothing moved, all known
    centres = (np.arange(32) + 0.5) * GRID.cell - GRID.range
    now, then = to_frame(boxes[t, 0], ego_pose), to_frame(boxes[t - 3, 0], ego_pose)
    poly_now, poly_then = Polygon(corners(now)).buffer(1e-9), Polygon(corners(then)).buffer(1e-9)
    covered = vacated = 0
    for r, y in enumerate(centres):
        for c, x in enumerate(centres):
            dx, dy, known = flow[1, :, r, c]
            if poly_now.contains(Point(x, y)):
                covered += 1
                source = np.array([x + dx, y + dy])
                assert known == 1 and poly_then.contains(Point(*source))
                # rigid: the distance to the car's centre is kept
                assert np.isclose(np.hypot(x - now[0], y - now[1]), np.hypot(*(source - then[:2])), atol=1e-4)
            elif poly_then.contains(Point(x, y)):
                vacated += 1
                assert known == 0 and dx == 0 and dy == 0  # what appears here is unknown
            else:
                assert known == 1 and dx == 0 and dy == 0  # static (the parked and creeping cars too)
    assert covered >= 6 and vacated >= 3


def test_forward_motion_sends_each_covered_cell_rigidly_into_the_later_footprint():
    boxes = _cars()
    boxes[:, 0, 4] = 0.3 + 0.1 * np.arange(6)  # the driving car turns as well
    ego_pose = np.array([1.0, -1.0, 0.4])
    t, tau = 5, np.array([0, 3])
    future = forward_motion(boxes[t - tau], boxes[t], ego_pose, GRID)
    assert future.shape == (2, 3, 32, 32) and future.dtype == np.float32
    assert np.allclose(future[0, :2], 0, atol=1e-5) and future[0, 2].sum() > 0  # tau = 0: cars covered, none moves
    centres = (np.arange(32) + 0.5) * GRID.cell - GRID.range
    def grown(box):
        box = box.copy()
        box[2:4] += 2 * FORWARD_MARGIN
        return Polygon(corners(box)).buffer(1e-9)

    polys = [(grown(to_frame(boxes[t - 3, n], ego_pose)), grown(to_frame(boxes[t, n], ego_pose)), n) for n in range(3)]
    driving = 0
    for r, y in enumerate(centres):
        for c, x in enumerate(centres):
            dx, dy, covered = future[1, :, r, c]
            owner = [(then, now, n) for then, now, n in polys if then.contains(Point(x, y))]
            if not owner:
                assert covered == 0 and dx == 0 and dy == 0
                continue
            then, now, n = owner[0]
            assert covered == 1 and now.contains(Point(x + dx, y + dy))
            if n == 0:
                driving += 1
                t0, t1 = to_frame(boxes[t - 3, 0], ego_pose), to_frame(boxes[t, 0], ego_pose)
                assert np.isclose(np.hypot(x - t0[0], y - t0[1]), np.hypot(x + dx - t1[0], y + dy - t1[1]), atol=1e-4)
            elif n == 1:
                assert np.hypot(dx, dy) < 1e-5  # parked
    assert driving >= 6


def test_forward_motion_leaves_out_the_cars_a_sender_did_not_see():
    boxes = _cars()
    ego_pose = np.array([1.0, -1.0, 0.4])
    both = forward_motion(boxes[[2, 2]], boxes[5], ego_pose, GRID)
    seen = np.array([[True, True, True], [False, True, True]])  # the second sender missed the driving car
    partial = forward_motion(boxes[[2, 2]], boxes[5], ego_pose, GRID, seen=seen)
    assert np.array_equal(partial[0], both[0])
    driving = both[0, 2].astype(bool) & (np.hypot(both[0, 0], both[0, 1]) > 1)
    assert driving.sum() >= 6 and (partial[1][:, driving] == 0).all()
    assert np.array_equal(partial[1][:, ~driving], both[1][:, ~driving])
