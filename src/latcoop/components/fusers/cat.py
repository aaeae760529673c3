"""``cat``: concatenate the ego with the mean of its present neighbours, 1x1 conv back to C."""

from __future__ import annotations

from typing import Optional

import torch
from torch import Tensor, nn

from latcoop.components.fusers._common import check_feature_inputs, masked_neighbour_mean
from latcoop.core.registry import register


@register("fuser", "cat")
class CatFuser(nn.Module):
    """fused = ReLU(conv1x1(concat(ego, masked mean of present neighbours))), 2C -> C.

    Concatenating a *mean* (rather than every slot) keeps the layer independent of the number of
    neighbour slots J and of their order; with no neighbour present the mean is zeros.

    Args:
        channels: C of the collaboration layer (``${encoder.channels}``).
    """

    stage = "feature"
    uses_neighbours = True
    has_attention = False

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.channels = channels
        self.mix = nn.Conv2d(2 * channels, channels, kernel_size=1)

    def forward(
        self, ego: Tensor, neighbours: Tensor, mask: Tensor, attention: Optional[Tensor] = None
    ) -> Tensor:
        """ego [B, C, h, w], neighbours [B, J, C, h, w], mask [B, J] -> fused [B, C, h, w]."""
        check_feature_inputs("cat", self.channels, ego, neighbours, mask, attention)
        pooled = masked_neighbour_mean(neighbours, mask)
        return torch.relu(self.mix(torch.cat([ego, pooled], dim=1)))
