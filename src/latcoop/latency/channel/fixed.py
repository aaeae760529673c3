"""The same latency on every link (SyncNet's release, OpenCOOD's ``sim`` setting)."""

from __future__ import annotations

import numpy as np

from latcoop.core.errors import ConfigError
from latcoop.core.registry import register
from latcoop.latency.channel.base import Channel, check_delay, check_tau, is_delay


@register("channel", "fixed")
class FixedChannel(Channel):
    """tau frames on every link; ``continuous``: a real-valued delay (``tau=0.5`` is 100 ms)."""

    def __init__(self, tau: float = 5, drop: float = 0.0, seed: int = 0, continuous: bool = False) -> None:
        super().__init__(drop, seed)
        self.continuous = bool(continuous)
        if self.continuous:
            self.tau = check_delay(tau, "channel.tau")
        else:
            if is_delay(tau) and int(tau) != tau:  # a valid real delay, asked for in whole frames
                raise ConfigError(f"channel.tau={tau!r} is not a whole number of frames: set channel.continuous=true for a real-valued delay.")
            self.tau = check_tau(tau, "channel.tau")

    @property
    def max_tau(self) -> float:
        return self.tau

    def draw_tau(self, rng: np.random.Generator, num_links: int) -> np.ndarray:
        return np.full(num_links, self.tau, dtype=np.float64 if self.continuous else np.int64)

    def _args(self) -> str:
        return f"tau={self.tau}"
