"""``single``: no collaboration, the ego's own feature (the lower bound)."""

from __future__ import annotations

from typing import Optional

from torch import Tensor, nn

from latcoop.components.fusers._common import check_feature_inputs
from latcoop.registry import register


@register("fuser", "single")
class SingleFuser(nn.Module):
    """Returns the ego feature unchanged; neighbours, mask and attention are ignored.

    Args:
        channels: C of the collaboration layer (``${encoder.channels}``), checked against the input.
    """

    stage = "feature"
    has_attention = False

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.channels = channels

    def forward(
        self, ego: Tensor, neighbours: Tensor, mask: Tensor, attention: Optional[Tensor] = None
    ) -> Tensor:
        """ego [B, C, h, w] -> the same tensor (see the fuser contract in docs/fusers.md)."""
        check_feature_inputs("single", self.channels, ego, neighbours, mask, attention)
        return ego
