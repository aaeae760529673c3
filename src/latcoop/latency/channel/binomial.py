"""CoBEVFlow-style irregular latency: tau ~ Binomial(n, p) frames per link."""

from __future__ import annotations

import numpy as np

from latcoop.core.registry import register
from latcoop.latency.channel.base import Channel, check_probability, check_tau


@register("channel", "binomial")
class BinomialChannel(Channel):
    """tau ~ Binomial(n, p); mean n * p frames (CoBEVFlow: n = 10, p = 0.1 / 0.3 / 0.5)."""

    def __init__(self, n: int = 10, p: float = 0.3, drop: float = 0.0, seed: int = 0) -> None:
        super().__init__(drop, seed)
        self.n = check_tau(n, "channel.n")
        self.p = check_probability(p, "channel.p")

    @property
    def max_tau(self) -> int:
        return self.n

    def draw_tau(self, rng: np.random.Generator, num_links: int) -> np.ndarray:
        return rng.binomial(self.n, self.p, num_links).astype(np.int64)

    def _args(self) -> str:
        return f"n={self.n}, p={self.p}"
