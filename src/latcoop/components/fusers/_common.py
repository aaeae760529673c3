"""Shared input checks and masking helpers for the fusers (not a component itself)."""

from __future__ import annotations

from typing import Optional

import torch
from torch import Tensor, nn

from latcoop.core.errors import ConfigError


def check_feature_inputs(
    name: str,
    channels: int,
    ego: Tensor,
    neighbours: Tensor,
    mask: Tensor,
    attention: Optional[Tensor] = None,
) -> None:
    """Raise a ConfigError naming both shapes when a feature-stage fuser's inputs do not fit.

    Expected: ego [B, C, h, w], neighbours [B, J, C, h, w], mask [B, J] bool, attention
    [B, J, 1, h, w] or None, with C == ``channels``.
    """
    if ego.dim() != 4:
        raise ConfigError(
            f"fuser {name} expects the ego feature as [B, C, h, w], got shape {list(ego.shape)}."
        )
    b, c, h, w = ego.shape
    if c != channels:
        raise ConfigError(
            f"fuser {name} was built for {channels} channels (fuser.channels) but the ego feature has "
            f"{c} channels (shape {list(ego.shape)}). Set fuser.channels to ${{encoder.channels}}."
        )
    if neighbours.dim() != 5 or neighbours.shape[0] != b or tuple(neighbours.shape[2:]) != (c, h, w):
        raise ConfigError(
            f"fuser {name}: neighbour features must be [B, J, C, h, w] = [{b}, J, {c}, {h}, {w}] to match "
            f"the ego feature {list(ego.shape)}, got {list(neighbours.shape)}."
        )
    j = neighbours.shape[1]
    if mask.dtype != torch.bool or tuple(mask.shape) != (b, j):
        raise ConfigError(
            f"fuser {name}: the neighbour mask must be a bool tensor of shape [B, J] = [{b}, {j}], got "
            f"{mask.dtype} {list(mask.shape)}."
        )
    if attention is not None and tuple(attention.shape) != (b, j, 1, h, w):
        raise ConfigError(
            f"fuser {name}: precomputed attention must be [B, J, 1, h, w] = [{b}, {j}, 1, {h}, {w}], got "
            f"{list(attention.shape)}."
        )


def zero_absent(neighbours: Tensor, mask: Tensor) -> Tensor:
    """Neighbours with absent slots set to exactly 0 (``where``, so NaN/inf garbage cannot leak)."""
    return torch.where(mask[:, :, None, None, None], neighbours, 0.0)


def stack_agents(ego: Tensor, neighbours: Tensor, mask: Tensor) -> tuple[Tensor, Tensor]:
    """Ego first, then the neighbours: agents [B, 1+J, C, h, w] (absent zeroed), present [B, 1+J]."""
    agents = torch.cat([ego[:, None], zero_absent(neighbours, mask)], dim=1)
    present = torch.cat([mask.new_ones(mask.shape[0], 1), mask], dim=1)
    return agents, present


def masked_neighbour_mean(neighbours: Tensor, mask: Tensor) -> Tensor:
    """Mean over present neighbours [B, C, h, w]; zeros for an ego with no neighbour present."""
    total = zero_absent(neighbours, mask).sum(dim=1)
    count = mask.sum(dim=1).clamp(min=1).to(neighbours.dtype)
    return total / count[:, None, None, None]


class ParameterFreeFuser(nn.Module):
    """Shared frame of the fusers without weights (single, max, mean, sum): the contract's input
    checks, then ``fuse``. Subclasses set ``name`` and implement ``fuse``.

    Args:
        channels: C of the collaboration layer (``${encoder.channels}``), checked against the input.
    """

    stage = "feature"
    uses_neighbours = True
    has_attention = False
    name = "fuser"

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.channels = channels

    def forward(self, ego: Tensor, neighbours: Tensor, mask: Tensor, attention: Optional[Tensor] = None) -> Tensor:
        """ego [B, C, h, w], neighbours [B, J, C, h, w], mask [B, J] -> fused [B, C, h, w]."""
        check_feature_inputs(self.name, self.channels, ego, neighbours, mask, attention)
        return self.fuse(ego, neighbours, mask)

    def fuse(self, ego: Tensor, neighbours: Tensor, mask: Tensor) -> Tensor:
        raise NotImplementedError
