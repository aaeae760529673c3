"""The sender's own velocity estimate for ``bev_flow source=grid``: what a neighbour computes from
its last k LiDAR grids (its own, at full resolution and frame rate) and sends beside its features.

Each older grid is first moved into the sender's newest frame by its own poses (the sender knows
its ego-motion), so what remains between the frames is the traffic's motion. A cost volume, the
overlap of each frame's occupancy with the next one's shifted by every (dx, dy) within ``search``
cells at half the grid's resolution (1 m: +-4 m per 0.2 s frame is 20 m/s), says how far each patch
moved; a small strided CNN reads the cost volumes beside the aligned grids and outputs the velocity
of every cell of the collaboration layer (feature cells per frame, x then y, in the sender's newest
frame), zero at the start. At 0.5 m a car moves 4-7 cells per frame, which the 2 m feature cells
blur. (The cost volume's soft arg-max alone, untrained, was tried as the estimate during the round
of 2026-12-25 and not kept: on ten validation batches it erred more than the learnt estimators and
moved parked cars; a car's sparse LiDAR returns overlap little from frame to frame.)
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from latcoop.geometry.se2 import relative
from latcoop.geometry.warp import warp_to_ego

SEARCH = 4  # cost-volume half window, cells of twice the grid's size


def _act() -> nn.Module:
    return nn.LeakyReLU(0.1, inplace=True)


def cost_volume(earlier: Tensor, later: Tensor, search: int) -> Tensor:
    """[N, (2s+1)^2, h, w]: at each cell p of ``later`` [N, 1, h, w], its overlap (3x3 neighbourhood
    mean) with ``earlier`` at p - (dx, dy), for every shift within ``search`` cells (rows: dy, then dx)."""
    n, _, h, w = later.shape
    size = 2 * search + 1
    patches = F.unfold(earlier, size, padding=search).view(n, size * size, h, w)  # earlier at p + offset - search
    overlap = patches.flip(1) * later  # flipped: channel (dy, dx) holds earlier at p - (dy - s, dx - s)
    return F.avg_pool2d(overlap, 3, 1, 1)


class GridVelocity(nn.Module):
    """[E, k, Z, H, W] grids (oldest first, each in its own capture frame) -> [E, 2, H/stride, W/stride].

    Args:
        z_cells: Z, the grid's height cells.
        history: k grids per link.
        stride: the collaboration layer's stride (a power of 2, at least 2).
        width: channels of the CNN at full resolution (doubled at each stride-2 level).
        max_flow: the largest velocity, feature cells per frame (tanh bound).
    """

    def __init__(self, z_cells: int, history: int, stride: int, width: int, max_flow: float) -> None:
        super().__init__()
        levels = int(stride).bit_length() - 1  # bev_flow checked that stride is a power of 2, >= 2
        self.max_flow = float(max_flow)
        self.stem = nn.Sequential(nn.Conv2d(z_cells * (2 * history - 1), width, 3, padding=1), _act(),
                                  nn.Conv2d(width, 2 * width, 3, stride=2, padding=1), _act())
        pairs = (2 * SEARCH + 1) ** 2 * (history - 1)
        layers: list[nn.Module] = [nn.Conv2d(2 * width + pairs, 2 * width, 3, padding=1), _act()]
        channels = 2 * width
        for _ in range(levels - 1):
            layers += [nn.Conv2d(channels, 2 * channels, 3, stride=2, padding=1), _act()]
            channels *= 2
        for dilation in (1, 2, 4):  # context at the collaboration layer: a fast car crosses cells
            layers += [nn.Conv2d(channels, channels, 3, padding=dilation, dilation=dilation), _act()]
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
        x = self.stem(torch.cat([aligned.flatten(1, 2), (aligned[:, 1:] - aligned[:, :-1]).flatten(1, 2)], dim=1))
        occupancy = F.max_pool2d(aligned.amax(2).flatten(0, 1).unsqueeze(1), 2).view(e, k, 1, *x.shape[-2:])
        costs = [cost_volume(occupancy[:, q], occupancy[:, q + 1], SEARCH) for q in range(k - 1)]
        return self.max_flow * torch.tanh(self.out(self.body(torch.cat([x, *costs], dim=1))))
