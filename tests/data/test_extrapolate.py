"""Kinematic extrapolation of car boxes (the bound data.supervision=extrapolated renders)."""

from __future__ import annotations

import numpy as np
import pytest

from latcoop.data.world.extrapolate import extrapolate_boxes


def _drive(steps: int, speed: float, accel: float = 0.0, turn: float = 0.0, yaw: float = 0.3) -> np.ndarray:
    """Boxes [steps, 1, 5] of one car driven by the model itself: speed += accel, yaw += turn, then move."""
    x, y, out = 2.0, -1.0, []
    for _ in range(steps):
        out.append([x, y, 4.5, 2.0, yaw])
        speed += accel
        yaw += turn
        x, y = x + speed * np.cos(yaw), y + speed * np.sin(yaw)
    return np.array(out)[:, None, :]


@pytest.mark.parametrize("accel, turn", [(0.0, 0.0), (0.3, 0.0), (-0.1, 0.0), (0.0, 0.1), (0.2, -0.15)])
def test_a_car_that_keeps_its_motion_is_found_where_it_is(accel, turn):
    track = _drive(12, speed=1.5, accel=accel, turn=turn)
    for k, tau in ((3, 1), (3, 5), (3, 8), (4, 5)):
        predicted = extrapolate_boxes(track[: 12 - tau][-k:], tau)
        np.testing.assert_allclose(predicted, track[-1], atol=1e-9)


def test_what_the_history_cannot_show_is_not_invented():
    track = _drive(6, speed=1.0, accel=0.25)
    assert np.array_equal(extrapolate_boxes(track[-1:], 4), track[-1])  # k = 1: no motion known
    no_accel = extrapolate_boxes(track[-2:], 3)  # k = 2: constant speed, no acceleration
    step = np.linalg.norm(track[-1, 0, :2] - track[-2, 0, :2])
    assert np.isclose(np.linalg.norm(no_accel[0, :2] - track[-1, 0, :2]), 3 * step)
    assert np.array_equal(extrapolate_boxes(track, 0), track[-1])


def test_parked_cars_stay_braking_cars_stop_and_reversing_cars_keep_reversing():
    parked = np.repeat(np.array([[[5.0, 5.0, 4.5, 2.0, 1.0]]]), 3, axis=0)
    assert np.array_equal(extrapolate_boxes(parked, 10), parked[-1])
    braking = _drive(3, speed=1.0, accel=-0.4)  # speed 0.6, 0.2, then it would go negative
    stopped = extrapolate_boxes(braking, 10)
    travelled = np.linalg.norm(stopped[0, :2] - braking[-1, 0, :2])
    assert np.isclose(travelled, 0.0, atol=1e-9)  # 0.2 - 0.4 < 0: stays at zero speed
    backwards = np.array([[[0.0, 0.0, 4.5, 2.0, 0.0]], [[-1.0, 0.0, 4.5, 2.0, 0.0]], [[-2.0, 0.0, 4.5, 2.0, 0.0]]])
    np.testing.assert_allclose(extrapolate_boxes(backwards, 2)[0, :2], [-4.0, 0.0])


def test_cars_are_extrapolated_independently():
    a, b = _drive(5, 1.0, turn=0.1), _drive(5, 2.0, accel=0.1, yaw=-1.0)
    both = extrapolate_boxes(np.concatenate([a, b], 1)[:3], 2)
    np.testing.assert_allclose(both, np.concatenate([a[-1], b[-1]]), atol=1e-9)


def test_bad_history_is_a_clear_error():
    with pytest.raises(ValueError, match=r"\[k >= 1, N, 5\]"):
        extrapolate_boxes(np.zeros((3, 5)), 2)
