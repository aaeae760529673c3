"""Links with memory: a two-state (Gilbert-Elliott) Markov channel, good and congested.

Every link (scene, ego, sender) carries its own chain over the scene's frames: from a draw of the
stationary law at frame 0, it moves from good to congested with probability ``p_good_to_bad`` per
frame and back with ``p_bad_to_good``, so congestion comes in bursts of 1 / p_bad_to_good frames on
average. In each state latency is exponential with the state's mean (rounded to frames, clipped)
and messages drop with the state's probability. A link's recent delays therefore predict its next,
which no independent channel allows. The chain is a function of (seed, split, epoch, scene, ego,
sender) alone and each frame's draw of (that, frame): val/test draws are identical in every run.
"""

from __future__ import annotations

import numpy as np

from latcoop.core.errors import ConfigError, DataError
from latcoop.core.registry import register
from latcoop.latency.channel.base import SPLIT_IDS, Channel, Links, check_probability, check_tau_range
from latcoop.latency.channel.exponential import rounded_exponential
from latcoop.latency.frames import MAX_TAU

GOOD, BAD = 0, 1
_CHAIN = 7919  # keeps the chains' generators apart from the samples' ones


@register("channel", "gilbert_elliott")
class GilbertElliottChannel(Channel):
    """Two-state Markov latency and drops per link, over time.

    Args:
        p_good_to_bad: probability per frame that a good link becomes congested.
        p_bad_to_good: probability per frame that a congested link recovers.
        good_mean, bad_mean: mean latency (frames) in each state (exponential, rounded, clipped).
        good_drop, bad_drop: probability that a message is lost in each state.
        max_tau, min_tau: latency bounds (frames).
        seed: the chains' and the draws' seed.
    """

    def __init__(
        self,
        p_good_to_bad: float = 0.1,
        p_bad_to_good: float = 0.3,
        good_mean: float = 1.0,
        bad_mean: float = 8.0,
        good_drop: float = 0.0,
        bad_drop: float = 0.2,
        max_tau: int = MAX_TAU,
        min_tau: int = 0,
        seed: int = 0,
    ) -> None:
        super().__init__(0.0, seed)
        self.p = (check_probability(p_good_to_bad, "channel.p_good_to_bad"), check_probability(p_bad_to_good, "channel.p_bad_to_good"))
        self.drops = np.array([check_probability(good_drop, "channel.good_drop"), check_probability(bad_drop, "channel.bad_drop")])
        if sum(self.p) == 0:
            raise ConfigError("channel.p_good_to_bad and channel.p_bad_to_good are both 0: the chain never moves; use channel=exponential instead.")
        for key, value in (("good_mean", good_mean), ("bad_mean", bad_mean)):
            if not float(value) > 0:
                raise ConfigError(f"channel.{key}={value} must be a positive number of frames.")
        self.means = np.array([good_mean, bad_mean], dtype=np.float64)
        self.min_tau, self._max = check_tau_range(min_tau, max_tau)

    @property
    def max_tau(self) -> int:
        return self._max

    @property
    def congested_share(self) -> float:
        """The stationary probability of the congested state."""
        return self.p[0] / (self.p[0] + self.p[1])

    def states(self, links: Links) -> np.ndarray:
        """Int [J]: each link's state at ``links.frame`` (0 good, 1 congested)."""
        split = SPLIT_IDS.get(links.split, 3)
        out = np.empty(len(links.neighbours), dtype=np.int64)
        for j, sender in enumerate(np.asarray(links.neighbours)):  # data loading: J chains of <= T steps
            rng = np.random.default_rng([self.seed, _CHAIN, split, int(links.epoch), int(links.scene), int(links.ego), int(sender)])
            steps = rng.random(int(links.frame) + 1)
            state = BAD if steps[0] < self.congested_share else GOOD
            for u in steps[1:]:
                state = (BAD if u < self.p[0] else GOOD) if state == GOOD else (GOOD if u < self.p[1] else BAD)
            out[j] = state
        return out

    def sample(self, rng: np.random.Generator, num_links: int, links: Links | None = None) -> tuple[np.ndarray, np.ndarray]:
        if links is None or len(links.neighbours) != num_links:
            raise DataError(
                "channel=gilbert_elliott keeps a state per link over time and needs each sample's scene, frame and "
                "agents, which this data does not give: use it with data=default (or another synthetic world) or "
                "V2X-Sim, or choose an independent channel (e.g. channel=exponential)."
            )
        state = self.states(links)
        tau = rounded_exponential(rng, self.means[state], self.min_tau, self._max)
        delivered = rng.random(num_links) >= self.drops[state]
        return tau, delivered

    def _args(self) -> str:
        return (
            f"p_good_to_bad={self.p[0]}, p_bad_to_good={self.p[1]}, means={self.means.tolist()}, "
            f"drops={self.drops.tolist()}, max_tau={self._max}, min_tau={self.min_tau}"
        )
