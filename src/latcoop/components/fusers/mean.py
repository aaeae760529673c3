"""``mean``: element-wise mean over the ego and its present neighbours."""

from __future__ import annotations

from torch import Tensor

from latcoop.components.fusers._common import ParameterFreeFuser, zero_absent
from latcoop.core.registry import register


@register("fuser", "mean")
class MeanFuser(ParameterFreeFuser):
    """fused = (ego + sum of present neighbours) / (1 + number present); absent slots never count."""

    name = "mean"

    def fuse(self, ego: Tensor, neighbours: Tensor, mask: Tensor) -> Tensor:
        total = ego + zero_absent(neighbours, mask).sum(dim=1)
        count = 1 + mask.sum(dim=1).to(ego.dtype)
        return total / count[:, None, None, None]
