"""Supervising a compensator's flow with the world's own motion (``model.flow_weight``).

A warping compensator learns its flow only through the features it moves: where a car went, the
stale map is flat road, whose gradient does not point back to the car, so a moved car pulls the
flow only from within a cell of where it already is. A world that knows each car's motion can say
where every cell's content was (``latcoop.data.motion.motion_flow``) and train the flow on it
directly, everywhere at once.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

from latcoop.geometry.warp import sample_flow, target_flow, warp_to_ego


def flow_loss(flow: Tensor, motion_flow: Tensor, range_m: float, static_weight: float) -> Tensor:
    """Mean absolute flow error (cells) on the cells that moved, plus ``static_weight`` times the
    mean on the static cells (target 0); cells mostly vacated by a moved car (what appears there
    is unknown) are left out. ``flow`` [E, 2, h, w] as ``Compensated.flow``."""
    target, known = target_flow(motion_flow, tuple(flow.shape[-2:]), range_m)
    error = (flow - target).abs().sum(1, keepdim=True)  # [E, 1, h, w]
    moving, static = _regions(target, known)
    loss = error.new_zeros(())
    if moving.any():
        loss = loss + error[moving].mean()
    if static.any():
        loss = loss + static_weight * error[static].mean()
    return loss


def flow_agreement(flow: Tensor, motion_flow: Tensor, range_m: float) -> dict[str, Tensor]:
    """How far a learnt flow follows the world's motion, as sums over the cells of ``flow_loss``
    (divide ``*_sum`` by ``*_cells``): the flow error and the flow's size on moving and on static
    cells, the motion's size on moving cells, and on moving cells ``along`` = sum(flow . motion) and
    ``motion_sq`` = sum(|motion|^2), whose ratio is the share of the motion the flow follows (1: all
    of it, 0: none, or a flow unrelated to it)."""
    target, known = target_flow(motion_flow, tuple(flow.shape[-2:]), range_m)
    moving, static = _regions(target, known)
    size, error = flow.abs().sum(1, keepdim=True), (flow - target).abs().sum(1, keepdim=True)
    return dict(
        moving_cells=moving.sum(), static_cells=static.sum(),
        error_moving_sum=error[moving].sum(), error_static_sum=error[static].sum(),
        flow_moving_sum=size[moving].sum(), flow_static_sum=size[static].sum(),
        motion_moving_sum=target.abs().sum(1, keepdim=True)[moving].sum(),
        along=(flow * target).sum(1, keepdim=True)[moving].sum(), motion_sq=target.square().sum(1, keepdim=True)[moving].sum(),
    )


def _regions(target: Tensor, known: Tensor) -> tuple[Tensor, Tensor]:
    """The moving and the static cells [E, 1, h, w] of a target flow; cells mostly vacated by a
    moved car (known <= 0.5) are in neither."""
    valid = known > 0.5
    moving = valid & (target.abs().sum(1, keepdim=True) > 0.05)
    return moving, valid & ~moving


def moved_by_true_motion(stale: Tensor, motion_flow: Tensor, range_m: float, mode: str = "flow") -> Tensor:
    """The stale map [E, C, h, w] moved along the world's own motion (``model.oracle``'s flow modes).

    ``flow``: each cell a moved car covers at t reads where its content was; ``flow_erase``: also
    the cells only the car's old footprint covers are emptied (no ghost); ``flow_wide``: both one
    feature cell wider, since the encoder spreads a car over the cells around it (a cell next to a
    moved car's footprint moves with the car's mean flow there, and one next to its old footprint
    that no new footprint reaches is emptied).
    """
    flow, known = target_flow(motion_flow, tuple(stale.shape[-2:]), range_m)
    keep = None
    if mode == "flow_erase":
        keep = known >= 0.5
    elif mode == "flow_wide":
        covered = (flow.abs().sum(1, keepdim=True) > 0).to(flow.dtype)  # cells a moved car covers at t
        near = F.avg_pool2d(covered, 3, 1, 1, count_include_pad=False)
        around = F.avg_pool2d(flow * covered, 3, 1, 1, count_include_pad=False) / near.clamp_min(1e-6)
        flow = torch.where((covered == 0) & (near > 0), around, flow)
        vacated = F.max_pool2d((known < 0.5).to(flow.dtype), 3, 1, 1)
        keep = (vacated == 0) | (near > 0)
    elif mode != "flow":
        raise ValueError(f"unknown flow oracle {mode!r}")
    moved = sample_flow(stale, flow)
    return moved if keep is None else moved * keep


def flow_in_sender_frame(motion_flow: Tensor, pose: Tensor, range_m: float) -> Tensor:
    """``motion_flow`` [E, 3, H, W] in the ego's frame at t -> the same in each sender's frame
    (``pose`` [E, 3]: the sender's frame in the ego's, as ``warp_to_ego`` takes it), nearest cell;
    cells beyond the ego's grid are static and known."""
    x, y, yaw = pose.unbind(-1)
    cos, sin = torch.cos(yaw), torch.sin(yaw)
    inverse = torch.stack([-(cos * x + sin * y), sin * x - cos * y, -yaw], -1)  # the ego's frame in the sender's
    c, s = cos[:, None, None], sin[:, None, None]
    fields = torch.cat([motion_flow[:, :2], 1 - motion_flow[:, 2:3]], 1)  # unknown, so that outside reads known
    fields = warp_to_ego(fields, inverse, range_m, mode="nearest")
    vx, vy = fields[:, 0], fields[:, 1]  # vectors turn with the frame: R(-yaw) v
    return torch.cat([torch.stack([c * vx + s * vy, -s * vx + c * vy], 1), 1 - fields[:, 2:3]], 1)


def grid_moved_by_true_motion(grid: Tensor, motion_flow: Tensor, range_m: float) -> Tensor:
    """A grid [E, Z, H, W] with every moved car's cells read from where they were (``motion_flow``
    [E, 3, H, W] in the grid's frame and resolution) and the cells only an old footprint covers
    emptied: the traffic moved before encoding, not after (``model.oracle=grid_flow``).
    Nearest-cell reads: occupancy stays 0 or 1, as the encoder knows it."""
    cell_m = 2 * range_m / grid.shape[-1]
    return sample_flow(grid, motion_flow[:, :2] / cell_m, mode="nearest") * motion_flow[:, 2:3]


def motion_loss(
    displacement: Tensor, forward_motion: Tensor, range_m: float, static_weight: float, tau: Tensor
) -> Tensor:
    """``model.motion_weight``: mean absolute error of the displacement per frame of latency (cells
    per frame: a velocity error, so that long latencies, whose future the history cannot tell, do
    not drown the short ones) on the cells a car covers (moving or parked), plus ``static_weight``
    times the mean on the others (target 0). ``displacement`` [E, 2, h, w] as
    ``Compensated.displacement``; links with tau 0 are left out."""
    late = tau > 0
    displacement, forward_motion = displacement[late], forward_motion[late]
    target, covered = target_flow(forward_motion, tuple(displacement.shape[-2:]), range_m)  # the same pooling, forward
    frames = tau[late].to(displacement.dtype).view(-1, 1, 1, 1)
    error = (displacement - target).abs().sum(1, keepdim=True) / frames
    car = covered > 0.25
    loss = error.new_zeros(())
    if car.any():
        loss = loss + error[car].mean()
    if (~car).any():
        loss = loss + static_weight * error[~car].mean()
    return loss
