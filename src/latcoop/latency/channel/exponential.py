"""The paper's random latency: exponential with a given mean, rounded to frames and clipped."""

from __future__ import annotations

import numpy as np

from latcoop.core.errors import ConfigError
from latcoop.core.registry import register
from latcoop.latency.channel.base import Channel, check_tau_range
from latcoop.latency.frames import MAX_TAU


@register("channel", "exponential")
class ExponentialChannel(Channel):
    """tau = clip(round(X), min_tau, max_tau), X ~ Exponential(mean) in frames, per link.

    Rounding and clipping shift the realised mean slightly below ``mean`` (mean 5, max 10: 4.32).
    ``continuous``: no rounding, real-valued delays (``mean=0.5`` is 100 ms on average): with
    sensor phases (``data.timing``) the ages the ego sees are then real too.
    """

    def __init__(
        self, mean: float = 5.0, max_tau: int = MAX_TAU, min_tau: int = 0, drop: float = 0.0, seed: int = 0,
        continuous: bool = False,
    ) -> None:
        super().__init__(drop, seed)
        self.continuous = bool(continuous)
        if not mean > 0:
            raise ConfigError(f"channel.mean={mean} must be positive (frames).")
        self.mean = float(mean)
        self.min_tau, self._max = check_tau_range(min_tau, max_tau)

    @property
    def max_tau(self) -> int:
        return self._max

    def draw_tau(self, rng: np.random.Generator, num_links: int) -> np.ndarray:
        if self.continuous:
            return np.clip(rng.exponential(np.full(num_links, self.mean)), self.min_tau, self._max)
        return rounded_exponential(rng, np.full(num_links, self.mean), self.min_tau, self._max)

    def _args(self) -> str:
        return f"mean={self.mean}, max_tau={self._max}, min_tau={self.min_tau}" + (", continuous=True" if self.continuous else "")


def rounded_exponential(rng: np.random.Generator, mean: np.ndarray, min_tau: int, max_tau: int) -> np.ndarray:
    """Int64 latencies ``clip(round(Exponential(mean)), min_tau, max_tau)``, one per entry of ``mean``."""
    return np.clip(np.rint(rng.exponential(mean)), min_tau, max_tau).astype(np.int64)
