"""Pose error independent per agent and frame: white Gaussian noise on x, y and yaw."""

from __future__ import annotations

import numpy as np

from latcoop.core.registry import register
from latcoop.latency.pose_error.base import PoseError


@register("pose_error", "gaussian")
class GaussianPoseError(PoseError):
    """Error ~ N(0, diag(std_x_m^2, std_y_m^2, std_yaw_deg^2)) per agent and frame, independent in time.

    OpenCOOD's and HEAL's pose noise (standard deviations, not mean offsets); for std_x_m = std_y_m
    the error in the agent's frame is distributed as one in map coordinates.
    """

    def unit_errors(self, rng: np.random.Generator, num_agents: int, num_frames: int) -> np.ndarray:
        return rng.standard_normal((num_agents, num_frames, 3))
