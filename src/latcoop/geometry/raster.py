"""Boxes drawn onto a BEV map: each cell a box covers takes that box's value (``box_field``).

The object-level motion field of ``box_flow``: a car's cells share its one displacement, so a
2 m cell half on the car and half on the road moves with the car instead of hedging between the two.
"""

from __future__ import annotations

import torch
from torch import Tensor

from latcoop.core.errors import DataError


def box_field(
    boxes: Tensor, values: Tensor, mask: Tensor, size: tuple[int, int], range_m: float, margin: float = 0.0
) -> tuple[Tensor, Tensor]:
    """``values`` [N, M, V] of the boxes [N, M, 5] (x, y, length, width, yaw; metres, in the map's
    frame) written onto a map of ``size`` (h, w) cells spanning [-range_m, range_m] (column = x,
    row = y): -> (field [N, V, h, w], covered [N, 1, h, w] bool). A cell whose centre lies inside a
    box grown by ``margin`` metres takes its value; where boxes overlap, the one whose centre is
    nearest wins; uncovered cells are 0. ``mask`` [N, M] bool marks the real boxes.
    """
    if boxes.dim() != 3 or boxes.shape[-1] != 5 or values.shape[:2] != boxes.shape[:2] or mask.shape != boxes.shape[:2]:
        raise DataError(
            f"box_field needs boxes [N, M, 5], values [N, M, V] and mask [N, M]; got {tuple(boxes.shape)}, "
            f"{tuple(values.shape)}, {tuple(mask.shape)}."
        )
    n, m = mask.shape
    h, w = size
    if m == 0:
        return values.new_zeros(n, values.shape[-1], h, w), torch.zeros(n, 1, h, w, dtype=torch.bool, device=mask.device)
    cell_x, cell_y = 2 * range_m / w, 2 * range_m / h
    ys, xs = torch.meshgrid(
        (torch.arange(h, device=boxes.device, dtype=boxes.dtype) + 0.5) * cell_y - range_m,
        (torch.arange(w, device=boxes.device, dtype=boxes.dtype) + 0.5) * cell_x - range_m,
        indexing="ij",
    )
    dx = xs.reshape(1, 1, -1) - boxes[..., 0:1]  # [N, M, h*w]
    dy = ys.reshape(1, 1, -1) - boxes[..., 1:2]
    c, s = torch.cos(boxes[..., 4:5]), torch.sin(boxes[..., 4:5])
    along, across = c * dx + s * dy, -s * dx + c * dy
    inside = (along.abs() <= boxes[..., 2:3] / 2 + margin) & (across.abs() <= boxes[..., 3:4] / 2 + margin) & mask[..., None]
    distance = torch.where(inside, dx.square() + dy.square(), torch.full_like(dx, float("inf")))
    nearest = distance.argmin(dim=1)  # [N, h*w]
    covered = inside.any(dim=1)
    field = torch.gather(values, 1, nearest[..., None].expand(-1, -1, values.shape[-1]))  # [N, h*w, V]
    field = torch.where(covered[..., None], field, torch.zeros_like(field))
    return field.permute(0, 2, 1).reshape(n, -1, h, w), covered.view(n, 1, h, w)
