"""The same latency on every link (SyncNet's release, OpenCOOD's ``sim`` setting)."""

from __future__ import annotations

import numpy as np

from latcoop.core.registry import register
from latcoop.latency.channel.base import Channel, check_tau


@register("channel", "fixed")
class FixedChannel(Channel):
    """tau frames on every link."""

    def __init__(self, tau: int = 5, drop: float = 0.0, seed: int = 0) -> None:
        super().__init__(drop, seed)
        self.tau = check_tau(tau, "channel.tau")

    @property
    def max_tau(self) -> int:
        return self.tau

    def draw_tau(self, rng: np.random.Generator, num_links: int) -> np.ndarray:
        return np.full(num_links, self.tau, dtype=np.int64)

    def _args(self) -> str:
        return f"tau={self.tau}"
