"""``single``: no collaboration, the ego's own feature (the lower bound)."""

from __future__ import annotations

from torch import Tensor

from latcoop.components.fusers._common import ParameterFreeFuser
from latcoop.core.registry import register


@register("fuser", "single")
class SingleFuser(ParameterFreeFuser):
    """Returns the ego feature unchanged; neighbours and mask are ignored."""

    name = "single"
    uses_neighbours = False  # so a learnable compensator beside it is a configuration error

    def fuse(self, ego: Tensor, neighbours: Tensor, mask: Tensor) -> Tensor:
        return ego
