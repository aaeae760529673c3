"""Supervising a compensator's flow with the world's own motion (``model.flow_weight``).

A warping compensator learns its flow only through the features it moves: where a car went, the
stale map is flat road, whose gradient does not point back to the car, so a moved car pulls the
flow only from within a cell of where it already is. A world that knows each car's motion can say
where every cell's content was (``latcoop.data.motion.motion_flow``) and train the flow on it
directly, everywhere at once.
"""

from __future__ import annotations

from torch import Tensor

from latcoop.geometry.warp import target_flow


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
