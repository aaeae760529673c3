"""Latency from the link rate: a message of B bytes takes 8 B / rate seconds on the wire.

Per link and sample (each message meets its own link conditions):

    latency_s = processing_ms / 1000 + 8 * message_bytes / rate + queue_s
    rate      = rate_mbit_s * 1e6 * exp(rate_sigma * N(0, 1))      bit/s, log-normal, median rate_mbit_s
    queue_s   = jitter_ms / 1000 * Exp(1)                          exponential, mean jitter_ms
    tau       = ceil(latency_s / 0.2 s)                            frames (a message captured at t
                                                                   is first usable at t + tau)

A message with tau > ``max_tau`` is dropped (as is any message with probability ``drop``).
``message_bytes`` is not a key of the YAML: ``latcoop.run.build.build_channel`` computes it from the
model's configuration (``latcoop.latency.message_size``), so ``encoder.compression`` and
``encoder.precision`` change the latency without touching the channel.
"""

from __future__ import annotations

import logging
import math
from typing import Optional

import numpy as np

from latcoop.core.errors import ConfigError, is_number
from latcoop.core.registry import register
from latcoop.latency.channel.base import Channel, Links, check_tau
from latcoop.latency.frames import FRAME_S, MAX_TAU

log = logging.getLogger("latcoop")

# A latency this close below a frame boundary (in frames) counts as that frame: 3 * 0.2 s / 0.2 s
# is 3.0000000000000004 in floating point, which must not round up to 4.
BOUNDARY_FRAMES = 1e-9
# Below this arrival probability (an upper bound that ignores queueing) the run is told that
# (nearly) every message will be dropped.
HOPELESS = 1e-3


def _positive(value: float, key: str, what: str, example: str) -> float:
    if not (is_number(value) and value > 0):
        raise ConfigError(f"channel.{key}={value!r} must be a positive number ({what}), e.g. channel.{key}={example}.")
    return float(value)


def _non_negative(value: float, key: str, what: str) -> float:
    if not (is_number(value) and value >= 0):
        raise ConfigError(f"channel.{key}={value!r} must be a number >= 0 ({what}); 0 turns it off.")
    return float(value)


def mean_latency_s(message_bytes: float, rate_mbit_s: float, rate_sigma: float, processing_ms: float, jitter_ms: float) -> float:
    """E[latency_s] in seconds, before rounding up and dropping: with a log-normal rate,
    E[1 / rate] = exp(rate_sigma**2 / 2) / median."""
    wire_s = 8.0 * message_bytes / (rate_mbit_s * 1e6) * math.exp(rate_sigma**2 / 2)
    return processing_ms / 1e3 + wire_s + jitter_ms / 1e3


@register("channel", "bandwidth")
class BandwidthChannel(Channel):
    """tau = ceil((processing + 8 * bytes / rate + queueing) / 0.2 s) per link; tau > max_tau is dropped.

    Args:
        message_bytes: bytes of one message (injected by ``build_channel`` from the model config).
        rate_mbit_s: median link rate in Mbit/s (1e6 bit/s).
        rate_sigma: standard deviation of ln(rate) (dimensionless); 0 = every link at ``rate_mbit_s``.
        processing_ms: fixed delay per message in ms (encoding, decoding, protocol stack).
        jitter_ms: mean of the exponential queueing delay in ms; 0 = none.
        max_tau: latest usable message age in frames; later messages are dropped.
        drop: probability that a message is lost regardless of its latency.
        seed: the channel's seed (draws keyed by (seed, split, sample, epoch) as every channel's).
    """

    def __init__(
        self,
        message_bytes: Optional[int] = None,
        rate_mbit_s: float = 10.0,
        rate_sigma: float = 0.5,
        processing_ms: float = 20.0,
        jitter_ms: float = 10.0,
        max_tau: int = MAX_TAU,
        drop: float = 0.0,
        seed: int = 0,
    ) -> None:
        super().__init__(drop, seed)
        if message_bytes is None:
            raise ConfigError(
                "channel bandwidth needs the message size: build it with latcoop.run.build.build_channel(cfg), which "
                "computes message_bytes from the model config, or pass message_bytes=<bytes per message>."
            )
        if isinstance(message_bytes, bool) or int(message_bytes) != message_bytes or message_bytes < 0:
            raise ConfigError(f"channel.message_bytes={message_bytes!r} must be a whole number of bytes >= 0.")
        self.message_bytes = int(message_bytes)
        self.rate_mbit_s = _positive(rate_mbit_s, "rate_mbit_s", "the median link rate in Mbit/s", "10")
        self.rate_sigma = _non_negative(rate_sigma, "rate_sigma", "the standard deviation of ln(rate)")
        self.processing_ms = _non_negative(processing_ms, "processing_ms", "the processing delay in ms")
        self.jitter_ms = _non_negative(jitter_ms, "jitter_ms", "the mean queueing delay in ms")
        self._max = check_tau(max_tau, "channel.max_tau")
        self._warn_if_hopeless()

    @property
    def max_tau(self) -> int:
        return self._max

    def draw_latency_s(self, rng: np.random.Generator, num_links: int) -> np.ndarray:
        """Latency in seconds of ``num_links`` messages (float64); the rates, then the queueing
        delays are drawn, always both, so the draw order does not depend on the parameters."""
        rate_bit_s = self.rate_mbit_s * 1e6 * np.exp(self.rate_sigma * rng.standard_normal(num_links))
        queue_s = self.jitter_ms / 1e3 * rng.standard_exponential(num_links)
        return self.processing_ms / 1e3 + 8.0 * self.message_bytes / rate_bit_s + queue_s

    def draw_tau(self, rng: np.random.Generator, num_links: int) -> np.ndarray:
        """tau in frames, rounded up and not yet capped (``sample`` drops tau > max_tau)."""
        frames = self.draw_latency_s(rng, num_links) / FRAME_S
        return np.maximum(np.ceil(frames - BOUNDARY_FRAMES), 0).astype(np.int64)

    def sample(self, rng: np.random.Generator, num_links: int, links: Links | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Like every channel's, but a message older than ``max_tau`` is dropped (its tau is
        capped at ``max_tau`` so the sample's history stays inside the data's reach)."""
        tau, delivered = super().sample(rng, num_links, links)
        late = tau > self._max
        return np.where(late, self._max, tau), delivered & ~late

    def mean_latency_s(self) -> float:
        """E[latency_s] before rounding up and dropping (``mean_latency_s`` of this channel's arguments)."""
        return mean_latency_s(self.message_bytes, self.rate_mbit_s, self.rate_sigma, self.processing_ms, self.jitter_ms)

    def arrival_bound(self) -> float:
        """An upper bound on P(tau <= max_tau): the probability that processing plus transmission
        alone fit in ``max_tau`` frames (queueing only adds delay)."""
        budget_s = self._max * FRAME_S - self.processing_ms / 1e3
        if budget_s < 0:
            return 0.0
        if self.message_bytes == 0:
            return 1.0
        if budget_s == 0:
            return 0.0
        needed_mbit_s = 8.0 * self.message_bytes / budget_s / 1e6
        if self.rate_sigma == 0:
            return float(self.rate_mbit_s >= needed_mbit_s)
        z = math.log(self.rate_mbit_s / needed_mbit_s) / self.rate_sigma
        return 0.5 * (1.0 + math.erf(z / math.sqrt(2.0)))

    def _warn_if_hopeless(self) -> None:
        bound = self.arrival_bound()
        if bound < HOPELESS:
            how = "every message will be dropped" if bound == 0 else f"at most {bound:.1e} of the messages arrive"
            log.warning(
                "channel bandwidth: a message of %d bytes cannot arrive within max_tau=%d frames (%.1f s) at "
                "rate_mbit_s=%g (rate_sigma=%g, processing_ms=%g): %s. Raise channel.rate_mbit_s or "
                "channel.max_tau, or send less (encoder.compression, encoder.precision).",
                self.message_bytes, self._max, self._max * FRAME_S, self.rate_mbit_s, self.rate_sigma,
                self.processing_ms, how,
            )

    def _args(self) -> str:
        return (
            f"message_bytes={self.message_bytes}, rate_mbit_s={self.rate_mbit_s}, rate_sigma={self.rate_sigma}, "
            f"processing_ms={self.processing_ms}, jitter_ms={self.jitter_ms}, max_tau={self._max}"
        )
