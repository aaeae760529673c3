"""When each message arrives: the delivery schedule of a stream (``latcoop stream``).

In a window sample the channel draws each link's age once per ego frame. In a stream every
*message* (one sender, one capture) gets its own delay from the channel, at its capture frame, and
arrives ``delay`` frames after its capture instant (whole or real frames; with sensor phases the
instants are the agents' own), unless dropped; at ego frame t a link holds what has arrived by the
ego's capture of t,
so a message can arrive after a newer one (out of order, never used) and a link's age grows while
nothing new arrives. With a fixed delay and no drops both views give the same samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from latcoop.latency.channel.base import Channel, Links
from latcoop.latency.frames import FRAME_US

# the epoch of the messages' generators: apart from every training epoch's sample draws
STREAM_EPOCH = 1_000_003


@dataclass
class Schedule:
    """The messages of one ego's links over a scene: ``arrival`` [J, T] the instant each capture
    arrives (microseconds, as ``latcoop.data.world.timing``; ``np.inf`` if dropped), ``delivered`` [J, T] bool."""

    arrival: np.ndarray
    delivered: np.ndarray


def draw_schedule(
    channel: Channel, split: str, scene: int, ego: int, neighbours: np.ndarray, capture_us: np.ndarray
) -> Schedule:
    """Each capture's delay on every link, from ``channel`` at its capture frame; a function of
    (channel seed, split, scene, ego, capture) only. ``capture_us`` [J, T]: the senders' capture instants."""
    neighbours = np.asarray(neighbours)
    frames = capture_us.shape[1]
    arrival = np.full((len(neighbours), frames), np.inf)
    delivered = np.zeros((len(neighbours), frames), dtype=bool)
    for c in range(frames):  # data preparation: one draw per capture frame
        key = (scene * frames + c) * 64 + ego  # one generator per (scene, capture, ego); scenes have < 64 agents
        tau, ok = channel.sample(channel.generator(split, key, STREAM_EPOCH), len(neighbours), Links(split, 0, scene, c, ego, neighbours))
        arrival[:, c] = np.where(ok, capture_us[:, c] + np.rint(np.asarray(tau, dtype=np.float64) * FRAME_US), np.inf)
        delivered[:, c] = ok
    return Schedule(arrival, delivered)


def received(schedule: Schedule, t: int, present_us: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    """At ego frame t (captured at ``present_us``): each link's k newest captures that have arrived,
    oldest first ([J, k]; a link with fewer repeats its oldest), and whether anything has arrived
    at all ([J] bool)."""
    captures = np.arange(t + 1)
    arrived = schedule.arrival[:, : t + 1] <= present_us  # [J, t+1]
    newest_first = np.sort(np.where(arrived, captures, -1), axis=1)[:, ::-1][:, :k]  # [J, k], -1: none
    present = newest_first[:, 0] >= 0
    oldest = np.where(newest_first >= 0, newest_first, t + 1).min(axis=1, keepdims=True)
    frames = np.where(newest_first >= 0, newest_first, oldest)[:, ::-1]
    return np.where(present[:, None], frames, t), present


def message_shares(schedule: Schedule, used: np.ndarray, first: int, span_us: tuple[int, int]) -> dict[str, int]:
    """Counts of the messages that fall in the evaluated frames [first, T) (arriving within
    ``span_us``, the ego's captures of ``first`` and of the frame after the last): ``used`` (the
    newest a link held at some evaluated frame; ``used`` [J, T] bool), ``late`` (arrived in time but
    after a newer one: never used), ``dropped`` (captured in that span and lost)."""
    in_span = (schedule.arrival >= span_us[0]) & (schedule.arrival < span_us[1])
    captured = np.zeros_like(schedule.delivered)
    captured[:, first:] = True
    return {
        "used": int((used & in_span).sum()),
        "late": int((in_span & ~used).sum()),
        "dropped": int((captured & ~schedule.delivered).sum()),
    }
