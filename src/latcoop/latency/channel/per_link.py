"""A fixed latency per neighbour slot (e.g. a slow RSU backhaul, a fast V2V link)."""

from __future__ import annotations

import numpy as np

from latcoop.core.errors import ConfigError
from latcoop.core.registry import register
from latcoop.latency.channel.base import Channel, check_tau


@register("channel", "per_link")
class PerLinkChannel(Channel):
    """``taus[j]`` frames on neighbour slot j (slots in agent order, the ego left out)."""

    def __init__(self, taus: list[int], drop: float = 0.0, seed: int = 0) -> None:
        super().__init__(drop, seed)
        if len(taus) == 0:
            raise ConfigError("channel.taus is empty: give one latency (frames) per neighbour link.")
        self.taus = np.array([check_tau(t, f"channel.taus[{i}]") for i, t in enumerate(taus)], dtype=np.int64)

    @property
    def max_tau(self) -> int:
        return int(self.taus.max())

    def draw_tau(self, rng: np.random.Generator, num_links: int) -> np.ndarray:
        if num_links != len(self.taus):
            raise ConfigError(
                f"channel per_link has {len(self.taus)} latencies (taus={self.taus.tolist()}) but each ego "
                f"has {num_links} neighbour links. Give exactly {num_links} values in channel.taus."
            )
        return self.taus.copy()

    def _args(self) -> str:
        return f"taus={self.taus.tolist()}"
