"""No pose error: every agent reports its true pose."""

from __future__ import annotations

import numpy as np

from latcoop.core.registry import register
from latcoop.latency.pose_error.base import PoseError


@register("pose_error", "none")
class NoPoseError(PoseError):
    """Exact poses (the default); nothing is drawn."""

    def __init__(self) -> None:
        super().__init__(std_x_m=0.0, std_y_m=0.0, std_yaw_deg=0.0, ego=False, seed=0)

    def unit_errors(self, rng: np.random.Generator, num_agents: int, num_frames: int) -> np.ndarray:
        return np.zeros((num_agents, num_frames, 3))

    def reported(self, poses: np.ndarray, split: str, scene: int, epoch: int = 0) -> np.ndarray:
        return np.asarray(poses, dtype=np.float64)

    def __repr__(self) -> str:
        return "NoPoseError()"
