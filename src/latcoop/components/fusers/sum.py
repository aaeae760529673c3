"""``sum``: element-wise sum over the ego and its present neighbours."""

from __future__ import annotations

from torch import Tensor

from latcoop.components.fusers._common import ParameterFreeFuser, zero_absent
from latcoop.core.registry import register


@register("fuser", "sum")
class SumFuser(ParameterFreeFuser):
    """fused = ego + sum of present neighbours (absent slots contribute exactly nothing)."""

    name = "sum"

    def fuse(self, ego: Tensor, neighbours: Tensor, mask: Tensor) -> Tensor:
        return ego + zero_absent(neighbours, mask).sum(dim=1)
