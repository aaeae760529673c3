"""The sender's own velocity estimate for ``bev_flow source=grid``: what a neighbour computes from
its last k LiDAR grids (its own, at full resolution and frame rate) and sends beside its features.

Each older grid is first moved into the sender's newest frame by its own poses (the sender knows
its ego-motion), so what remains between the frames is the traffic's motion; a small strided CNN
reads the k aligned grids and their differences and outputs the velocity of every cell of the
collaboration layer (feature cells per frame, x then y, in the sender's newest frame), zero at the
start. At 0.5 m a car moves 4-7 cells per frame, which the 2 m feature cells blur.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from latcoop.geometry.se2 import relative
from latcoop.geometry.warp import warp_to_ego


class GridVelocity(nn.Module):
    """[E, k, Z, H, W] grids (oldest first, each in its own capture frame) -> [E, 2, H/stride, W/stride].

    Args:
        z_cells: Z, the grid's height cells.
        history: k grids per link.
        stride: the collaboration layer's stride (a power of 2).
        width: channels of the CNN at full resolution (doubled at each stride-2 level).
        max_flow: the largest velocity, feature cells per frame (tanh bound).
    """

    def __init__(self, z_cells: int, history: int, stride: int, width: int, max_flow: float) -> None:
        super().__init__()
        levels = int(stride).bit_length() - 1
        if 2**levels != stride:
            raise ValueError(f"stride {stride} is not a power of 2")
        self.max_flow = float(max_flow)
        inputs = z_cells * (2 * history - 1)
        layers: list[nn.Module] = [nn.Conv2d(inputs, width, 3, padding=1), nn.LeakyReLU(0.1, inplace=True)]
        channels = width
        for _ in range(levels):
            layers += [nn.Conv2d(channels, 2 * channels, 3, stride=2, padding=1), nn.LeakyReLU(0.1, inplace=True)]
            channels *= 2
        for dilation in (1, 2, 4):  # context at the collaboration layer: a fast car crosses cells
            layers += [nn.Conv2d(channels, channels, 3, padding=dilation, dilation=dilation), nn.LeakyReLU(0.1, inplace=True)]
        self.body = nn.Sequential(*layers)
        self.out = nn.Conv2d(channels, 2, 1)
        nn.init.zeros_(self.out.weight)
        nn.init.zeros_(self.out.bias)

    def forward(self, grids: Tensor, poses: Tensor, range_m: float) -> Tensor:
        """grids [E, k, Z, H, W]; poses [E, k, 3] each capture frame in a common frame (the ego's)."""
        e, k = grids.shape[:2]
        newest = poses[:, -1:].expand(e, k, 3)
        into_newest = relative(poses, newest).reshape(e * k, 3)  # frame q in the newest frame
        aligned = warp_to_ego(grids.flatten(0, 1), into_newest, range_m, mode="nearest").view_as(grids)
        x = torch.cat([aligned.flatten(1, 2), (aligned[:, 1:] - aligned[:, :-1]).flatten(1, 2)], dim=1)
        return self.max_flow * torch.tanh(self.out(self.body(x)))
