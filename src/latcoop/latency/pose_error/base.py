"""The pose-error interface: per agent and frame, an error of the pose that agent *reports*.

A neighbour's message carries its capture time and the pose it reports for that capture; the ego
warps the message into its own frame with that pose. The error ``(dx, dy, dyaw)`` is drawn per
agent and frame and applied in the agent's own frame (x along its heading, y to its left):
``reported = true o error``, i.e. ``x' = x + cos(yaw) dx - sin(yaw) dy``,
``y' = y + sin(yaw) dx + cos(yaw) dy``, ``yaw' = yaw + dyaw``. Ground truth (boxes, the
supervision poses ``current_pose``) always uses the true poses.

The draw of one scene is a function of (seed, split, scene, epoch) only: every ego that receives a
neighbour's frame sees the same reported pose (it was broadcast once), a drift is one process over
the whole scene, and DDP ranks and data-loader workers agree without sharing state.
"""

from __future__ import annotations

import math

import numpy as np

from latcoop.core.errors import ConfigError, is_number
from latcoop.latency.channel.base import SPLIT_IDS

# Separates the pose-error streams from the channel's (whose entropy is [seed, split, epoch, index]):
# equal seeds must not make latency and pose error draw the same numbers.
POSE_STREAM = 0x504F5345  # "POSE"


class PoseError:
    """Base class: per-axis standard deviations, the ego option, the seed and the scene generator.

    Subclasses implement ``unit_errors``: standard-normal-marginal errors [A, T, 3] whose
    correlation in time defines the model; this class scales them by the standard deviations.

    Args:
        std_x_m: standard deviation (metres) of the error along the agent's heading; >= 0.
        std_y_m: standard deviation (metres) of the error across the agent's heading; >= 0.
        std_yaw_deg: standard deviation (degrees) of the heading error; >= 0.
        ego: also perturb the ego's own pose at t (what it believes its pose is); false: exact.
        seed: seed of the error draws (independent of the channel's seed).
    """

    name = "pose_error"

    def __init__(self, std_x_m: float = 0.2, std_y_m: float = 0.2, std_yaw_deg: float = 0.2, ego: bool = False, seed: int = 0) -> None:
        self.std_x_m = check_std(std_x_m, "std_x_m", "metres")
        self.std_y_m = check_std(std_y_m, "std_y_m", "metres")
        self.std_yaw_deg = check_std(std_yaw_deg, "std_yaw_deg", "degrees")
        if not isinstance(ego, (bool, np.bool_)):
            raise ConfigError(f"pose_error.ego={ego!r} must be true or false (perturb the ego's own pose or not).")
        if isinstance(seed, bool) or int(seed) != seed:
            raise ConfigError(f"pose_error.seed={seed!r} must be a whole number, e.g. pose_error.seed=1.")
        self.ego, self.seed = bool(ego), int(seed)

    @property
    def std(self) -> np.ndarray:
        """Standard deviations [3] of (x m, y m, yaw rad)."""
        return np.array([self.std_x_m, self.std_y_m, math.radians(self.std_yaw_deg)])

    def generator(self, split: str, scene: int, epoch: int = 0) -> np.random.Generator:
        """The generator of one scene's errors: a function of (seed, split, scene, epoch) only."""
        return np.random.default_rng([self.seed, SPLIT_IDS.get(split, 3), int(epoch), int(scene), POSE_STREAM])

    def unit_errors(self, rng: np.random.Generator, num_agents: int, num_frames: int) -> np.ndarray:
        """float64 [A, T, 3]: errors with zero mean and unit standard deviation per axis."""
        raise NotImplementedError

    def errors(self, split: str, scene: int, num_agents: int, num_frames: int, epoch: int = 0) -> np.ndarray:
        """float64 [A, T, 3]: every agent's error (x m, y m, yaw rad) at every frame of a scene."""
        unit = self.unit_errors(self.generator(split, scene, epoch), num_agents, num_frames)
        return unit * self.std

    def reported(self, poses: np.ndarray, split: str, scene: int, epoch: int = 0) -> np.ndarray:
        """The poses agents report, float64 [A, T, 3], from their true world poses [A, T, 3]."""
        poses = np.asarray(poses, dtype=np.float64)
        return perturb(poses, self.errors(split, scene, poses.shape[0], poses.shape[1], epoch))

    def _args(self) -> str:
        return ""

    def __repr__(self) -> str:
        extra = self._args()
        return (
            f"{type(self).__name__}(std_x_m={self.std_x_m}, std_y_m={self.std_y_m}, std_yaw_deg={self.std_yaw_deg}"
            f"{', ' + extra if extra else ''}, ego={self.ego}, seed={self.seed})"
        )


def perturb(poses: np.ndarray, errors: np.ndarray) -> np.ndarray:
    """``poses o errors``: world poses [..., 3] moved by errors [..., 3] given in each pose's own frame.

    The yaw is not wrapped: every consumer wraps the relative yaw, and leaving it alone keeps a zero
    error bit-for-bit equal to no error.
    """
    c, s = np.cos(poses[..., 2]), np.sin(poses[..., 2])
    dx, dy = errors[..., 0], errors[..., 1]
    return np.stack([poses[..., 0] + (c * dx - s * dy), poses[..., 1] + (s * dx + c * dy), poses[..., 2] + errors[..., 2]], -1)


def check_std(value: float, key: str, unit: str) -> float:
    """A standard deviation must be a finite number >= 0, and within what a pose can be wrong by
    (100 m, 180 degrees: beyond that the error's square overflows into nan losses)."""
    if not (is_number(value) and 0 <= value <= (180.0 if unit == "degrees" else 100.0)):
        raise ConfigError(
            f"pose_error.{key}={value!r} is not a standard deviation in {unit}: give a number from 0 to "
            f"{180 if unit == 'degrees' else 100} "
            f"(e.g. pose_error.{key}=0.2; 0 turns that axis off)."
        )
    return float(value)
