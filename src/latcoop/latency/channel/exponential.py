"""The paper's random latency: exponential with a given mean, rounded to frames and clipped."""

from __future__ import annotations

import numpy as np

from latcoop.core.errors import ConfigError
from latcoop.core.registry import register
from latcoop.latency.channel.base import Channel, check_tau
from latcoop.latency.frames import MAX_TAU


@register("channel", "exponential")
class ExponentialChannel(Channel):
    """tau = clip(round(X), min_tau, max_tau), X ~ Exponential(mean) in frames, per link.

    Rounding and clipping shift the realised mean slightly below ``mean`` (mean 5, max 10: 4.32).
    """

    def __init__(self, mean: float = 5.0, max_tau: int = MAX_TAU, min_tau: int = 0, drop: float = 0.0, seed: int = 0) -> None:
        super().__init__(drop, seed)
        if not mean > 0:
            raise ConfigError(f"channel.mean={mean} must be positive (frames).")
        self.mean = float(mean)
        self._max = check_tau(max_tau, "channel.max_tau")
        self.min_tau = check_tau(min_tau, "channel.min_tau")
        if self.min_tau > self._max:
            raise ConfigError(f"channel.min_tau={min_tau} exceeds channel.max_tau={max_tau}.")

    @property
    def max_tau(self) -> int:
        return self._max

    def draw_tau(self, rng: np.random.Generator, num_links: int) -> np.ndarray:
        return np.clip(np.rint(rng.exponential(self.mean, num_links)), self.min_tau, self._max).astype(np.int64)

    def _args(self) -> str:
        return f"mean={self.mean}, max_tau={self._max}, min_tau={self.min_tau}"
