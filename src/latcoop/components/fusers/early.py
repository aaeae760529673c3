"""``early``: merge the raw BEV grids of the ego and its neighbours before encoding (upper bound)."""

from __future__ import annotations

import torch
from torch import Tensor, nn

from latcoop.core.errors import ConfigError
from latcoop.core.registry import register


@register("fuser", "early")
class EarlyFuser(nn.Module):
    """Input-stage fusion: merged occupancy = max over the ego and present neighbours' grids.

    Neighbour grids must already be warped into the ego's current frame (with latency they are
    stale: early fusion then sees where things *were*). Binary occupancy makes max a logical OR;
    for soft grids (bilinear warping) max keeps the strongest evidence. The merged grid goes
    through the ordinary encoder; this module has no parameters.
    """

    stage = "input"
    uses_neighbours = True

    def forward(self, ego_bev: Tensor, neighbour_bev: Tensor, mask: Tensor) -> Tensor:
        """ego_bev [B, Z, H, W], neighbour_bev [B, J, Z, H, W], mask [B, J] bool -> merged [B, Z, H, W]."""
        if (
            ego_bev.dim() != 4
            or neighbour_bev.dim() != 5
            or (neighbour_bev.shape[0] != ego_bev.shape[0] or neighbour_bev.shape[2:] != ego_bev.shape[1:])
        ):
            raise ConfigError(
                f"fuser early expects ego_bev [B, Z, H, W] and neighbour_bev [B, J, Z, H, W] on the same "
                f"grid, got {list(ego_bev.shape)} and {list(neighbour_bev.shape)}."
            )
        if mask.dtype != torch.bool or tuple(mask.shape) != tuple(neighbour_bev.shape[:2]):
            raise ConfigError(
                f"fuser early: the neighbour mask must be bool [B, J] = {list(neighbour_bev.shape[:2])}, "
                f"got {mask.dtype} {list(mask.shape)}."
            )
        # absent slots become -inf so they can never win the max, whatever garbage they hold
        neighbours = neighbour_bev.masked_fill(~mask[:, :, None, None, None], float("-inf"))
        return torch.maximum(ego_bev, neighbours.amax(dim=1)) if neighbour_bev.shape[1] else ego_bev
