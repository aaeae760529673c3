"""``max``: element-wise maximum over the ego and its present neighbours."""

from __future__ import annotations

from typing import Optional

from torch import Tensor, nn

from latcoop.components.fusers._common import check_feature_inputs, stack_agents
from latcoop.registry import register


@register("fuser", "max")
class MaxFuser(nn.Module):
    """fused = max over {ego} + present neighbours, per channel and pixel (absent slots excluded).

    Args:
        channels: C of the collaboration layer (``${encoder.channels}``).
    """

    stage = "feature"
    has_attention = False

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.channels = channels

    def forward(
        self, ego: Tensor, neighbours: Tensor, mask: Tensor, attention: Optional[Tensor] = None
    ) -> Tensor:
        """ego [B, C, h, w], neighbours [B, J, C, h, w], mask [B, J] -> fused [B, C, h, w]."""
        check_feature_inputs("max", self.channels, ego, neighbours, mask, attention)
        agents, present = stack_agents(ego, neighbours, mask)
        # -inf for absent slots: the ego is always present, so every pixel keeps a finite maximum
        agents = agents.masked_fill(~present[:, :, None, None, None], float("-inf"))
        return agents.amax(dim=1)
