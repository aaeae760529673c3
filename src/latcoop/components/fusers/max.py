"""``max``: element-wise maximum over the ego and its present neighbours."""

from __future__ import annotations

from torch import Tensor

from latcoop.components.fusers._common import ParameterFreeFuser, stack_agents
from latcoop.core.registry import register


@register("fuser", "max")
class MaxFuser(ParameterFreeFuser):
    """fused = max over {ego} + present neighbours, per channel and pixel (absent slots excluded)."""

    name = "max"

    def fuse(self, ego: Tensor, neighbours: Tensor, mask: Tensor) -> Tensor:
        agents, present = stack_agents(ego, neighbours, mask)
        # -inf for absent slots: the ego is always present, so every pixel keeps a finite maximum
        agents = agents.masked_fill(~present[:, :, None, None, None], float("-inf"))
        return agents.amax(dim=1)
