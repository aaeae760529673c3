"""The world's true motion applied to a received map or grid: the motion oracles' operations."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

from latcoop.geometry.warp import sample_flow, target_flow, warp_to_ego


def moved_by_true_motion(stale: Tensor, motion_flow: Tensor, range_m: float, mode: str = "flow") -> Tensor:
    """The stale map [E, C, h, w] moved along the world's own motion (the oracles' flow modes).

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
    emptied: the traffic moved before encoding, not after (the ``grid_flow`` oracle).
    Nearest-cell reads: occupancy stays 0 or 1, as the encoder knows it."""
    cell_m = 2 * range_m / grid.shape[-1]
    return sample_flow(grid, motion_flow[:, :2] / cell_m, mode="nearest") * motion_flow[:, 2:3]
