"""Ground-truth boxes of an agent at a frame, in the agent's own frame.

Rule ``all``: every car whose centre lies in the grid square ``[-range, range]^2``.
Rule ``visible``: of those, only cars with >= 1 LiDAR point from at least one agent of the scene
(connected vehicles or RSU) at that frame. The agent's own car is never its own ground truth.
"""

from __future__ import annotations

import numpy as np

from latcoop.core.errors import ConfigError
from latcoop.data.world.boxes import to_frame
from latcoop.data.world.timing import cars_at_capture

GT_RULES = ("all", "visible")


def check_rule(rule: str) -> str:
    if rule not in GT_RULES:
        raise ConfigError(f"data.gt_rule='{rule}' is unknown; use one of: {', '.join(GT_RULES)}.")
    return rule


def ground_truth(scene: dict[str, np.ndarray], agents: np.ndarray, frames: np.ndarray, range_m: float, rule: str):
    """Boxes [P, N, 5] (agent frames) and mask [P, N] for (agent, frame) pairs given as arrays [P]."""
    agents, frames = np.asarray(agents).reshape(-1), np.asarray(frames).reshape(-1)
    # the traffic at the agent's capture instant (the frame tick unless sensors have phases)
    cars = cars_at_capture(scene, agents, frames).astype(np.float64)
    boxes = to_frame(cars, scene["agent_pose"][agents, frames].astype(np.float64))
    n = boxes.shape[1]
    mask = (np.abs(boxes[..., 0]) <= range_m) & (np.abs(boxes[..., 1]) <= range_m)
    mask &= np.arange(n)[None, :] != scene["agent_car"][agents][:, None]
    if rule == "visible":
        mask &= scene["counts"][:, frames].sum(axis=0) >= 1
    return boxes.astype(np.float32), mask


def compact(boxes: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Move real boxes to the front of the box axis and trim the padding to the longest row (>= 1)."""
    order = np.argsort(~mask, axis=-1, kind="stable")
    boxes = np.take_along_axis(boxes, order[..., None], axis=-2)
    mask = np.take_along_axis(mask, order, axis=-1)
    keep = max(int(mask.sum(axis=-1).max(initial=0)), 1)
    boxes, mask = boxes[..., :keep, :], mask[..., :keep]
    return np.where(mask[..., None], boxes, 0.0).astype(np.float32), mask
