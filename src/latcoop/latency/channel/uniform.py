"""Latency drawn uniformly from a range of whole frames, per link."""

from __future__ import annotations

import numpy as np

from latcoop.core.errors import ConfigError
from latcoop.core.registry import register
from latcoop.latency.channel.base import Channel, check_tau
from latcoop.latency.frames import MAX_TAU


@register("channel", "uniform")
class UniformChannel(Channel):
    """tau uniform on {low, ..., high} (both included)."""

    def __init__(self, low: int = 0, high: int = MAX_TAU, drop: float = 0.0, seed: int = 0) -> None:
        super().__init__(drop, seed)
        self.low, self.high = check_tau(low, "channel.low"), check_tau(high, "channel.high")
        if self.low > self.high:
            raise ConfigError(f"channel.low={low} exceeds channel.high={high}; swap them.")

    @property
    def max_tau(self) -> int:
        return self.high

    def draw_tau(self, rng: np.random.Generator, num_links: int) -> np.ndarray:
        return rng.integers(self.low, self.high + 1, num_links).astype(np.int64)

    def _args(self) -> str:
        return f"low={self.low}, high={self.high}"
