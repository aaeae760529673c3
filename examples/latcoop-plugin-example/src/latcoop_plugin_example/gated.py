"""``gated``: a per-pixel learned gate on each present neighbour, then a masked mean with the ego."""

from __future__ import annotations

from typing import Optional

import torch
from torch import Tensor, nn


class GatedMeanFuser(nn.Module):
    """fused = (ego + sum_j g_j * F_j) / (1 + sum_j g_j), g_j = sigmoid(conv1x1([ego, F_j])), absent j masked.

    Args:
        channels: C of the collaboration-layer feature.
    """

    stage = "feature"
    uses_neighbours = True
    has_attention = False

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.channels = channels
        self.gate = nn.Conv2d(2 * channels, 1, kernel_size=1)

    def forward(self, ego: Tensor, neighbours: Tensor, mask: Tensor, attention: Optional[Tensor] = None) -> Tensor:
        b, j, c, h, w = neighbours.shape
        pairs = torch.cat([ego.unsqueeze(1).expand(-1, j, -1, -1, -1), neighbours], dim=2)
        gates = torch.sigmoid(self.gate(pairs.flatten(0, 1))).view(b, j, 1, h, w)
        gates = gates * mask.view(b, j, 1, 1, 1).to(gates.dtype)
        return (ego + (gates * neighbours).sum(1)) / (1 + gates.sum(1))
