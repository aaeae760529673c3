"""``attention``: per-pixel multi-head attention across agents (the paper's transformer fuser)."""

from __future__ import annotations

import math
from typing import Optional

import torch
from torch import Tensor, nn

from latcoop.components.fusers._common import check_feature_inputs, stack_agents
from latcoop.core.errors import ConfigError
from latcoop.core.registry import register


@register("fuser", "attention")
class AttentionFuser(nn.Module):
    """A one-layer transformer over agents, independently at every pixel.

    Query = the ego's feature at the pixel; keys/values = every present agent's feature at that
    pixel, the ego's included (absent slots get -inf scores, so weight exactly 0). Projections are
    1x1 convs (per-pixel linear maps). With ``heads`` heads of C / heads channels:
    ``x = ego + W_o(MHA(ego, agents))``, then ``fused = x + FFN(x)`` (FFN = 1x1 conv C -> ff*C,
    ReLU, -> C). Its attention is internal and multi-head, so it exposes no attention function
    (``has_attention = False``) and ignores a precomputed ``attention``.

    Args:
        channels: C of the collaboration layer (``${encoder.channels}``).
        heads: attention heads; must divide ``channels``.
        ff_multiplier: hidden width of the feed-forward block, in multiples of C (0 = no FFN).
    """

    stage = "feature"
    uses_neighbours = True
    has_attention = False

    def __init__(self, channels: int, heads: int = 4, ff_multiplier: int = 2) -> None:
        super().__init__()
        if heads < 1 or channels % heads:
            raise ConfigError(
                f"fuser attention: heads={heads} must be >= 1 and divide channels={channels}. "
                "Choose fuser.heads from the divisors of encoder.channels."
            )
        if ff_multiplier < 0:
            raise ConfigError(f"fuser attention: ff_multiplier must be >= 0, got {ff_multiplier}.")
        self.channels = channels
        self.heads = heads
        self.query = nn.Conv2d(channels, channels, 1)
        self.key = nn.Conv2d(channels, channels, 1)
        self.value = nn.Conv2d(channels, channels, 1)
        self.out = nn.Conv2d(channels, channels, 1)
        self.ffn = (
            nn.Sequential(
                nn.Conv2d(channels, ff_multiplier * channels, 1),
                nn.ReLU(inplace=True),
                nn.Conv2d(ff_multiplier * channels, channels, 1),
            )
            if ff_multiplier > 0
            else None
        )

    def weights(self, query: Tensor, keys: Tensor, present: Tensor) -> Tensor:
        """Per-head softmax weights [B, A, heads, 1, h, w] from query [B, heads, d, h, w] and
        keys [B, A, heads, d, h, w]; absent agents (present [B, A] False) get weight 0."""
        scores = (query[:, None] * keys).sum(dim=3, keepdim=True) / math.sqrt(query.shape[2])
        scores = scores.masked_fill(~present[:, :, None, None, None, None], float("-inf"))
        return torch.softmax(scores, dim=1)

    def forward(
        self, ego: Tensor, neighbours: Tensor, mask: Tensor, attention: Optional[Tensor] = None
    ) -> Tensor:
        """ego [B, C, h, w], neighbours [B, J, C, h, w], mask [B, J] -> fused [B, C, h, w]."""
        check_feature_inputs("attention", self.channels, ego, neighbours, mask, attention)
        agents, present = stack_agents(ego, neighbours, mask)  # absent slots are zeros (finite)
        b, a, c, h, w = agents.shape
        d = c // self.heads
        flat = agents.flatten(0, 1)
        keys = self.key(flat).view(b, a, self.heads, d, h, w)
        values = self.value(flat).view(b, a, self.heads, d, h, w)
        query = self.query(ego).view(b, self.heads, d, h, w)
        mixed = (self.weights(query, keys, present) * values).sum(dim=1).view(b, c, h, w)
        x = ego + self.out(mixed)
        return x + self.ffn(x) if self.ffn is not None else x
