"""The channel interface: per-sample latency (in frames) and delivery of every link."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from latcoop.core.errors import ConfigError

SPLIT_IDS = {"train": 0, "val": 1, "test": 2, "predict": 2}


@dataclass(frozen=True)
class Links:
    """Who and when one sample's links are: what a channel with memory keys its state on.

    ``split`` and ``epoch`` as the sample's generator; ``scene`` the scene's index in its split,
    ``frame`` the ego's frame, ``ego`` its agent index and ``neighbours`` [J] the senders' indices.
    """

    split: str
    epoch: int
    scene: int
    frame: int
    ego: int
    neighbours: np.ndarray


class Channel:
    """Base class: draws ``tau`` per link and drops each message with probability ``drop``.

    Subclasses implement ``draw_tau`` and ``max_tau``. ``sample`` is the only draw the datasets
    use; it consumes the generator in a fixed order (latencies, then drops), so a sample's draw is
    a deterministic function of the generator's seed (see ``generator``).
    """

    name = "channel"
    continuous = False  # True: real-valued delays (frames of 0.2 s, e.g. 0.5 = 100 ms), else whole frames

    def __init__(self, drop: float = 0.0, seed: int = 0) -> None:
        self.drop = check_probability(drop, "channel.drop")
        self.seed = int(seed)

    @property
    def max_tau(self) -> int:
        """The largest latency this channel can produce (frames)."""
        raise NotImplementedError

    def draw_tau(self, rng: np.random.Generator, num_links: int) -> np.ndarray:
        raise NotImplementedError

    def sample(self, rng: np.random.Generator, num_links: int, links: Links | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(tau [num_links], delivered bool [num_links]) for one sample's links: int64 frames, or
        float64 frames for a ``continuous`` channel. ``links`` says who and when they are; the
        independent channels here ignore it."""
        tau = np.asarray(self.draw_tau(rng, num_links), dtype=np.float64 if self.continuous else np.int64).reshape(num_links)
        delivered = rng.random(num_links) >= self.drop
        return tau, delivered

    def generator(self, split: str, index: int, epoch: int = 0) -> np.random.Generator:
        """The generator of one sample: a function of (seed, split, sample index, epoch) only,
        so val/test draws are identical across runs, processes and data-loader workers."""
        return np.random.default_rng([self.seed, SPLIT_IDS.get(split, 3), int(epoch), int(index)])

    def _args(self) -> str:
        return ""

    def __repr__(self) -> str:
        extra = self._args()
        return f"{type(self).__name__}({extra + ', ' if extra else ''}drop={self.drop}, seed={self.seed})"


def is_delay(value) -> bool:
    """A finite, non-negative number (nan, inf, bools and text are not)."""
    number = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
    return bool(number and np.isfinite(value) and value >= 0)


def check_tau(value: int, what: str) -> int:
    """A latency must be a non-negative whole number of frames."""
    if not (is_delay(value) and int(value) == value):
        raise ConfigError(f"{what}={value!r} must be a non-negative whole number of frames (one frame = 0.2 s).")
    return int(value)


def check_delay(value: float, what: str) -> float:
    """A real-valued delay: a finite, non-negative number of frames (nan, inf and text fail)."""
    if not is_delay(value):
        raise ConfigError(f"{what}={value!r} must be a finite, non-negative delay in frames of 0.2 s (0.5 = 100 ms).")
    return float(value)


def check_tau_range(min_tau: int, max_tau: int) -> tuple[int, int]:
    """(min_tau, max_tau) as whole frames, the first not above the second."""
    low, high = check_tau(min_tau, "channel.min_tau"), check_tau(max_tau, "channel.max_tau")
    if low > high:
        raise ConfigError(f"channel.min_tau={min_tau} exceeds channel.max_tau={max_tau}.")
    return low, high


def check_probability(value: float, key: str) -> float:
    """A probability in [0, 1] (nan fails too), else one line naming ``key``."""
    if not 0.0 <= float(value) <= 1.0:
        raise ConfigError(f"{key}={value} must be a probability in [0, 1].")
    return float(value)
