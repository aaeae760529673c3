"""The pose-error model: the one place where the error of the poses agents report is decided.

Every option is one class in this package, registered in the ``pose_error`` group: ``none``,
``gaussian`` (independent per frame) and ``drift`` (Ornstein-Uhlenbeck, correlated in time).
"""

from latcoop.latency.pose_error.base import PoseError
from latcoop.latency.pose_error.drift import DriftPoseError
from latcoop.latency.pose_error.gaussian import GaussianPoseError
from latcoop.latency.pose_error.none import NoPoseError

__all__ = ["DriftPoseError", "GaussianPoseError", "NoPoseError", "PoseError"]
