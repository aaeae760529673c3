"""``mean``: element-wise mean over the ego and its present neighbours."""

from __future__ import annotations

from typing import Optional

from torch import Tensor, nn

from latcoop.components.fusers._common import check_feature_inputs, zero_absent
from latcoop.registry import register


@register("fuser", "mean")
class MeanFuser(nn.Module):
    """fused = (ego + sum of present neighbours) / (1 + number present); absent slots never count.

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
        check_feature_inputs("mean", self.channels, ego, neighbours, mask, attention)
        total = ego + zero_absent(neighbours, mask).sum(dim=1)
        count = 1 + mask.sum(dim=1).to(ego.dtype)
        return total / count[:, None, None, None]
