"""Where the traffic would be if each car kept its motion: kinematic extrapolation of car boxes.

The bound on what a compensator can predict from a message's history. A compensator sees the k
received frames only; the best it can do for a car is to track it through them and extrapolate.
:func:`extrapolate_boxes` does that with perfect tracking (the cars' true boxes in those frames)
and a constant turn rate and acceleration model, so the grid re-rendered with its boxes
(``data.supervision=extrapolated``) is what a compensator with a perfect tracker and this motion
model would send. What it gets wrong is the traffic's own choices (turning, braking) after the
newest received frame.
"""

from __future__ import annotations

import numpy as np

from latcoop.data.world.boxes import wrap


def extrapolate_boxes(history: np.ndarray, steps: int) -> np.ndarray:
    """Boxes [N, 5] ``steps`` frames after the last of ``history`` [k, N, 5] (oldest first).

    Each car moves along its heading (the box yaw) with the speed of its last frame step, changed
    by the acceleration of the last two steps (never below 0), and turns by the yaw change of its
    last step per frame. With k = 2 there is no acceleration, with k = 1 no motion at all.
    """
    history = np.asarray(history, dtype=np.float64)
    if history.ndim != 3 or history.shape[-1] != 5 or len(history) == 0:
        raise ValueError(f"history must be [k >= 1, N, 5] boxes, got shape {history.shape}.")
    newest = history[-1].copy()
    if len(history) == 1 or steps <= 0:
        return newest
    step = np.diff(history[..., :2], axis=0)  # [k - 1, N, 2]
    speed = np.linalg.norm(step[-1], axis=-1)
    accel = speed - np.linalg.norm(step[-2], axis=-1) if len(step) > 1 else np.zeros_like(speed)
    turn = wrap(history[-1, :, 4] - history[-2, :, 4])
    # a car that moves backwards against its box yaw would be sent forwards: keep its direction
    sign = np.where((step[-1] * np.stack([np.cos(newest[:, 4]), np.sin(newest[:, 4])], -1)).sum(-1) < 0, -1.0, 1.0)
    x, y, yaw = newest[:, 0], newest[:, 1], newest[:, 4]
    for _ in range(int(steps)):  # a few frames, vectorised over cars
        speed = np.maximum(speed + accel, 0.0)
        yaw = wrap(yaw + turn)
        x = x + sign * speed * np.cos(yaw)
        y = y + sign * speed * np.sin(yaw)
    newest[:, 0], newest[:, 1], newest[:, 4] = x, y, yaw
    return newest
