"""Pose error correlated in time, as a localiser drifts: a stationary Ornstein-Uhlenbeck process."""

from __future__ import annotations

import math

import numpy as np

from latcoop.core.errors import ConfigError, is_number
from latcoop.core.registry import register
from latcoop.latency.frames import FRAME_S
from latcoop.latency.pose_error.base import PoseError


@register("pose_error", "drift")
class DriftPoseError(PoseError):
    """Per agent and axis an Ornstein-Uhlenbeck process with time constant ``time_constant_s``.

    Sampled at the frames (``FRAME_S`` = 0.2 s) it is the AR(1) process
    ``e[n] = rho e[n-1] + sqrt(1 - rho^2) std w[n]``, ``rho = exp(-0.2 s / time_constant_s)``,
    started from its stationary law: at every frame the error has mean 0 and the configured standard
    deviation, and errors ``m`` frames apart have correlation ``rho^m``.

    Args:
        time_constant_s: correlation time T (seconds) of the drift; > 0. Large T: a slowly varying
            offset; T much below 0.2 s: nearly independent per frame (``gaussian``).
        std_x_m, std_y_m, std_yaw_deg, ego, seed: as ``PoseError`` (standard deviations of the
            stationary error).
    """

    def __init__(
        self,
        time_constant_s: float = 5.0,
        std_x_m: float = 0.2,
        std_y_m: float = 0.2,
        std_yaw_deg: float = 0.2,
        ego: bool = False,
        seed: int = 0,
    ) -> None:
        super().__init__(std_x_m, std_y_m, std_yaw_deg, ego, seed)
        if not (is_number(time_constant_s) and time_constant_s > 0):
            raise ConfigError(
                f"pose_error.time_constant_s={time_constant_s!r} is not a time constant in seconds: give a finite "
                "number > 0 (e.g. pose_error.time_constant_s=5.0), or use pose_error=gaussian for errors independent per frame."
            )
        self.time_constant_s = float(time_constant_s)

    @property
    def rho(self) -> float:
        """Correlation of the error between consecutive frames, exp(-0.2 s / T)."""
        return math.exp(-FRAME_S / self.time_constant_s)

    def unit_errors(self, rng: np.random.Generator, num_agents: int, num_frames: int) -> np.ndarray:
        innovations = rng.standard_normal((num_agents, num_frames, 3))
        # the first frame from the stationary law, later ones the innovation sqrt(1 - rho^2) w[n]
        innovations[:, 1:] *= math.sqrt(1.0 - self.rho**2)
        # e[n] = sum_{m <= n} rho^(n-m) innovation[m], as one product instead of a loop over frames
        lag = np.arange(num_frames)[:, None] - np.arange(num_frames)[None, :]
        weights = np.where(lag >= 0, self.rho ** np.maximum(lag, 0), 0.0)  # [T, T] lower triangle
        return np.einsum("nm,amc->anc", weights, innovations)

    def _args(self) -> str:
        return f"time_constant_s={self.time_constant_s}"
