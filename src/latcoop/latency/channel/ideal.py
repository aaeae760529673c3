"""No latency: every message arrives in the frame it was captured."""

from __future__ import annotations

import numpy as np

from latcoop.core.registry import register
from latcoop.latency.channel.base import Channel


@register("channel", "ideal")
class IdealChannel(Channel):
    """tau = 0 on every link (messages may still be dropped with probability ``drop``)."""

    @property
    def max_tau(self) -> int:
        return 0

    def draw_tau(self, rng: np.random.Generator, num_links: int) -> np.ndarray:
        return np.zeros(num_links, dtype=np.int64)
