"""When each agent's sensor fires, and where the traffic is at any instant.

A synchronised world (the default) captures every agent's frame m at m x 0.2 s. With phases
(``data.timing``) agent a captures its frame m at (m - phase_a) x 0.2 s plus its own jitter: the
scene stores those instants (``capture_us``, int64 microseconds, exact for whole frames) and the
traffic at each of them (``agent_cars``), from which the sweeps are rendered and the ground truth
is taken. Between two simulated frames the traffic is interpolated linearly (positions; yaw along
the shorter arc): at 5 Hz a car turning at 9 m/s strays from its arc by about 2 cm.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from latcoop.core.errors import ConfigError, DataError
from latcoop.data.world.boxes import wrap
from latcoop.latency.frames import FRAME_US

TIMING_PHASES = ("synchronised", "random")


@dataclass(frozen=True)
class TimingConfig:
    """When each agent's LiDAR fires (``latcoop.data.world.timing``).

    ``phase``: ``synchronised`` (every sensor at the frame ticks, the default), ``random`` (each
    agent's own phase, uniform in [0, 1) of the frame period, fixed per scene, drawn anew per
    scene), or one fraction in [0, 1) per agent; agent a captures its frame m at (m - phase_a) x
    0.2 s. ``jitter``: each capture's own offset, uniform in [-jitter, jitter] frames (below 0.5, so
    an agent's timestamps keep increasing).
    """

    phase: Any = "synchronised"
    jitter: float = 0.0

    def __post_init__(self) -> None:
        phase = self.phase
        if isinstance(phase, (list, tuple)):
            if not all(isinstance(p, (int, float)) and not isinstance(p, bool) and 0.0 <= p < 1.0 for p in phase):
                raise ConfigError(
                    f"data.timing.phase={list(phase)}: each agent's phase is a fraction of the frame period in [0, 1) "
                    "(0.5: 100 ms before its frame tick); or use 'synchronised' or 'random'."
                )
            object.__setattr__(self, "phase", tuple(float(p) for p in phase))
        elif phase not in TIMING_PHASES:
            raise ConfigError(
                f"data.timing.phase={phase!r}: use {' or '.join(TIMING_PHASES)}, or a list of one fraction of the "
                "frame period in [0, 1) per agent."
            )
        if isinstance(self.jitter, bool) or not isinstance(self.jitter, (int, float)) or not 0.0 <= self.jitter < 0.5:
            raise ConfigError(
                f"data.timing.jitter={self.jitter!r}: use a fraction of the frame period in [0, 0.5) (larger "
                "jitter would let an agent's capture times go back in time)."
            )

    @property
    def synchronised(self) -> bool:
        return self == TimingConfig()


def draw_capture_us(cfg: TimingConfig, agents: int, frames: int, rng: np.random.Generator) -> np.ndarray:
    """Int64 [A, T]: each agent's capture instant of each frame, microseconds from frame 0's tick."""
    if cfg.phase == "synchronised":
        phase = np.zeros(agents)
    elif cfg.phase == "random":
        phase = rng.random(agents)
    else:
        phase = np.asarray(cfg.phase, dtype=np.float64)
    jitter = rng.uniform(-cfg.jitter, cfg.jitter, (agents, frames)) if cfg.jitter > 0 else 0.0
    ticks = np.arange(frames)[None, :] - phase[:, None] + jitter
    return np.rint(ticks * FRAME_US).astype(np.int64)


def traffic_at(car_boxes: np.ndarray, at_us: np.ndarray) -> np.ndarray:
    """Boxes [..., N, 5] of every car at the instants ``at_us`` [...] (microseconds), interpolated
    between the simulated frames ``car_boxes`` [T, N, 5] (outside them: the nearest two, extended)."""
    frames = car_boxes.shape[0]
    u = np.asarray(at_us, dtype=np.float64) / FRAME_US
    low = np.clip(np.floor(u).astype(np.int64), 0, max(frames - 2, 0))
    high = np.minimum(low + 1, frames - 1)
    f = (u - low)[..., None]  # [..., 1]: one fraction per instant, for all its cars
    a, b = car_boxes[low].astype(np.float64), car_boxes[high].astype(np.float64)
    out = a + f[..., None] * (b - a)
    out[..., 4] = wrap(a[..., 4] + f * wrap(b[..., 4] - a[..., 4]))
    return out


def check_capture_us(capture_us: np.ndarray, where: str) -> None:
    """Every agent's capture instants must increase from frame to frame (one line naming ``where``)."""
    back = np.diff(capture_us, axis=1) <= 0
    if back.any():
        agent, frame = (int(v) for v in np.argwhere(back)[0])
        raise DataError(
            f"{where}: agent {agent}'s capture time goes back in time at frame {frame + 1} "
            f"({capture_us[agent, frame + 1] / 1e6:.6f} s after {capture_us[agent, frame] / 1e6:.6f} s): an agent's "
            "timestamps must increase; fix the file's capture_us (or lower data.timing.jitter)."
        )


def capture_us(scene: dict[str, np.ndarray]) -> np.ndarray:
    """The scene's capture instants [A, T] (microseconds): stored ones, else the frame ticks."""
    if "capture_us" in scene:
        return scene["capture_us"]
    agents, frames = scene["agent_pose"].shape[:2]
    return np.broadcast_to(np.arange(frames, dtype=np.int64) * FRAME_US, (agents, frames))


def cars_at_capture(scene: dict[str, np.ndarray], agents: np.ndarray, frames: np.ndarray) -> np.ndarray:
    """Boxes [..., N, 5] of every car when agent ``agents`` captured frame ``frames`` (broadcast)."""
    if "agent_cars" in scene:
        return scene["agent_cars"][agents, frames]
    return scene["car_boxes"][np.broadcast_to(frames, np.broadcast_shapes(np.shape(agents), np.shape(frames)))]
