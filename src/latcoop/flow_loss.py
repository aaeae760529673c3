"""Supervising a compensator's flow with the world's own motion (``model.flow_weight``).

A warping compensator learns its flow only through the features it moves: where a car went, the
stale map is flat road, whose gradient does not point back to the car, so a moved car pulls the
flow only from within a cell of where it already is. A world that knows each car's motion can say
where every cell's content was (``latcoop.data.motion.motion_flow``) and train the flow on it
directly, everywhere at once.
"""

from __future__ import annotations

import torch.nn.functional as F
from torch import Tensor


def target_flow(motion_flow: Tensor, size: tuple[int, int], range_m: float) -> tuple[Tensor, Tensor]:
    """The grid's backward motion at the feature map's resolution, in feature cells.

    ``motion_flow`` [E, 3, H, W] (x, y metres and known, per grid cell) -> (flow [E, 2, h, w] in
    cells of the feature map, x then y; known [E, 1, h, w], the share of known grid cells). A
    feature cell's flow is the mean over its known grid cells.
    """
    known = F.adaptive_avg_pool2d(motion_flow[:, 2:3], size)
    moved = F.adaptive_avg_pool2d(motion_flow[:, :2] * motion_flow[:, 2:3], size)
    cell_m = 2 * range_m / size[1]
    return moved / known.clamp_min(1e-6) / cell_m, known


def flow_loss(flow: Tensor, motion_flow: Tensor, range_m: float, static_weight: float) -> Tensor:
    """Mean absolute flow error (cells) on the cells that moved, plus ``static_weight`` times the
    mean on the static cells (target 0); cells mostly vacated by a moved car (what appears there
    is unknown) are left out. ``flow`` [E, 2, h, w] as ``Compensated.flow``."""
    target, known = target_flow(motion_flow, tuple(flow.shape[-2:]), range_m)
    error = (flow - target).abs().sum(1, keepdim=True)  # [E, 1, h, w]
    valid = known > 0.5
    moving = valid & (target.abs().sum(1, keepdim=True) > 0.05)
    static = valid & ~moving
    loss = error.new_zeros(())
    if moving.any():
        loss = loss + error[moving].mean()
    if static.any():
        loss = loss + static_weight * error[static].mean()
    return loss
