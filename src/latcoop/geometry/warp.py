"""Warp BEV maps from a neighbour's frame into the ego's frame with ``grid_sample``.

The grid covers ``[-range_m, range_m]`` in x (W axis) and y (H axis); with
``align_corners=False`` the normalised coordinate ``u = x / range_m`` spans exactly the grid's
outer edges, so metres convert to normalised units by a single division and no axis swap is
needed (docs/conventions.md).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

from latcoop.core.errors import ConfigError, DataError


def warp_theta(pose: Tensor, range_m: float) -> Tensor:
    """Affine ``theta`` [N, 2, 3] mapping normalised ego coordinates to normalised source ones.

    ``pose`` [N, 3] is the source frame expressed in the ego (target) frame. A target point
    ``p_T`` samples the source at ``p_S = R^T (p_T - t)``.
    """
    yaw = pose[:, 2]
    c, s = torch.cos(yaw), torch.sin(yaw)
    tx, ty = pose[:, 0] / range_m, pose[:, 1] / range_m
    row0 = torch.stack([c, s, -(c * tx + s * ty)], -1)
    row1 = torch.stack([-s, c, -(-s * tx + c * ty)], -1)
    return torch.stack([row0, row1], -2)


def warp_to_ego(maps: Tensor, pose: Tensor, range_m: float, mode: str = "bilinear") -> Tensor:
    """Resample ``maps`` [N, C, H, W] given in source frames into the ego frame.

    Args:
        maps: [N, C, H, W] one map per link, each in its own (source) frame.
        pose: [N, 3] source frame in the ego frame (x, y metres, yaw radians).
        range_m: half extent of the square grid in metres.
        mode: ``"bilinear"`` or ``"nearest"`` (grid_sample's interpolation).

    Returns:
        [N, C, H, W] maps in the ego frame; cells that fall outside the source grid are zero.
    """
    if maps.dim() != 4:
        raise DataError(f"warp_to_ego expects maps [N, C, H, W], got shape {tuple(maps.shape)}.")
    if pose.shape != (maps.shape[0], 3):
        raise DataError(
            f"warp_to_ego needs one pose (x, y, yaw) per map: maps {tuple(maps.shape)} need pose "
            f"[{maps.shape[0]}, 3], got {tuple(pose.shape)}."
        )
    if range_m <= 0:
        raise ConfigError(f"warp_to_ego range_m must be positive, got {range_m}.")
    if maps.shape[0] == 0:
        return maps.clone()
    theta = warp_theta(pose.to(maps.dtype), float(range_m))
    grid = F.affine_grid(theta, list(maps.shape), align_corners=False)
    return F.grid_sample(maps, grid, mode=mode, padding_mode="zeros", align_corners=False)


def sample_flow(maps: Tensor, flow: Tensor, padding: str = "zeros", mode: str = "bilinear") -> Tensor:
    """``maps`` [n, c, h, w] read at p + flow(p) (``flow`` [n, 2, h, w] in cells, x then y),
    bilinear (or ``mode="nearest"``, e.g. for occupancy).

    Zeros outside the map for features (nothing is known there); ``border`` for a flow field.
    """
    h, w = flow.shape[-2:]
    ys, xs = torch.meshgrid(
        torch.arange(h, device=flow.device, dtype=flow.dtype),
        torch.arange(w, device=flow.device, dtype=flow.dtype),
        indexing="ij",
    )
    # cell centres to grid_sample's normalised coordinates (align_corners=False): (2 p + 1) / size - 1
    x = (2 * (xs + flow[:, 0]) + 1) / w - 1
    y = (2 * (ys + flow[:, 1]) + 1) / h - 1
    grid = torch.stack([x, y], dim=-1)
    return F.grid_sample(maps, grid, mode=mode, padding_mode=padding, align_corners=False)


def vectors_to_ego(field: Tensor, pose: Tensor, range_m: float) -> Tensor:
    """A vector field [N, 2, H, W] (x, y components in each source frame) resampled into the ego
    frame as ``warp_to_ego`` does, its vectors turned by the source frame's yaw (``pose`` [N, 3])."""
    moved = warp_to_ego(field, pose, range_m)
    c, s = torch.cos(pose[:, 2]).view(-1, 1, 1), torch.sin(pose[:, 2]).view(-1, 1, 1)
    vx, vy = moved[:, 0], moved[:, 1]
    return torch.stack([c * vx - s * vy, s * vx + c * vy], dim=1)


def target_flow(motion_flow: Tensor, size: tuple[int, int], range_m: float) -> tuple[Tensor, Tensor]:
    """The grid's backward motion at the feature map's resolution, in feature cells (or, given
    ``forward_motion``, its forward motion and the share of each feature cell a car covers).

    ``motion_flow`` [E, 3, H, W] (x, y metres and known, per grid cell) -> (flow [E, 2, h, w] in
    cells of the feature map, x then y; known [E, 1, h, w], the share of known grid cells). A
    feature cell's flow is the mean over its known grid cells.
    """
    known = F.adaptive_avg_pool2d(motion_flow[:, 2:3], size)
    moved = F.adaptive_avg_pool2d(motion_flow[:, :2] * motion_flow[:, 2:3], size)
    cell_m = 2 * range_m / size[1]
    return moved / known.clamp_min(1e-6) / cell_m, known
