"""Forward splatting: move every cell of a map along its own displacement (the content goes where
the cell says, instead of each cell reading from somewhere, as ``grid_sample`` does).

A car's motion is known where the car *is* in the received map, so moving it forward needs no
estimate of where it will be (a backward warp does). Each cell is spread bilinearly over the four
cells around its destination, weighted by ``weight``; a destination holds the weighted mean of what
landed there when the weights sum to at least 1, and the weighted sum otherwise, so a cell that
everything left fades to zero (the cells a car vacated are cleared) and ``coverage`` says how much
landed.
"""

from __future__ import annotations

import torch
from torch import Tensor

from latcoop.core.errors import DataError


def forward_splat(maps: Tensor, displacement: Tensor, weight: Tensor) -> tuple[Tensor, Tensor]:
    """``maps`` [N, C, h, w] moved along ``displacement`` [N, 2, h, w] (cells, x then y) with the
    importance ``weight`` [N, 1, h, w] (> 0) of each source cell.

    Returns (moved [N, C, h, w], coverage [N, 1, h, w]: the weight that landed on each cell). A zero
    displacement with weight 1 returns ``maps`` exactly. Differentiable in all three inputs.
    """
    if maps.dim() != 4 or displacement.shape != (maps.shape[0], 2, *maps.shape[-2:]) or weight.shape != (
        maps.shape[0], 1, *maps.shape[-2:]
    ):
        raise DataError(
            f"forward_splat needs maps [N, C, h, w], displacement [N, 2, h, w] and weight [N, 1, h, w]; got "
            f"{tuple(maps.shape)}, {tuple(displacement.shape)}, {tuple(weight.shape)}."
        )
    n, c, h, w = maps.shape
    ys, xs = torch.meshgrid(
        torch.arange(h, device=maps.device, dtype=maps.dtype), torch.arange(w, device=maps.device, dtype=maps.dtype), indexing="ij"
    )
    x, y = xs + displacement[:, 0], ys + displacement[:, 1]  # [N, h, w] destinations
    x0, y0 = torch.floor(x), torch.floor(y)
    fx, fy = x - x0, y - y0
    rows = torch.arange(n, device=maps.device).view(n, 1, 1) * (h * w)
    source = maps.permute(0, 2, 3, 1).reshape(-1, c)  # [N*h*w, C]
    moved = maps.new_zeros(n * h * w, c)
    coverage = maps.new_zeros(n * h * w)
    for dx, dy in ((0, 0), (1, 0), (0, 1), (1, 1)):  # the four corners of the bilinear footprint
        xi, yi = x0 + dx, y0 + dy
        share = (fx if dx else 1 - fx) * (fy if dy else 1 - fy)
        inside = (xi >= 0) & (xi <= w - 1) & (yi >= 0) & (yi <= h - 1)
        share = torch.where(inside, share, torch.zeros_like(share)) * weight[:, 0]
        index = (rows + yi.clamp(0, h - 1).long() * w + xi.clamp(0, w - 1).long()).reshape(-1)
        moved = moved.index_add(0, index, source * share.reshape(-1, 1))
        coverage = coverage.index_add(0, index, share.reshape(-1))
    moved = moved / coverage.clamp_min(1.0).unsqueeze(1)
    return moved.view(n, h, w, c).permute(0, 3, 1, 2), coverage.view(n, 1, h, w)
