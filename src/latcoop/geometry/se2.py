"""SE(2) poses ``(x, y, yaw)`` as batched torch tensors.

A pose "A in B" maps points from frame A into frame B: ``p_B = R(yaw) p_A + (x, y)``
(docs/conventions.md). Every function broadcasts over leading dimensions.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

from latcoop.core.errors import DataError


def _check_pose(pose: Tensor, name: str = "pose") -> None:
    if pose.shape[-1] != 3:
        raise DataError(
            f"{name} must have shape [..., 3] (x, y, yaw), got {tuple(pose.shape)}. "
            "Pass SE(2) poses as (x, y, yaw) in metres and radians."
        )


def wrap_angle(angle: Tensor) -> Tensor:
    """Wrap angles to [-pi, pi)."""
    return torch.remainder(angle + math.pi, 2 * math.pi) - math.pi


def rotation(yaw: Tensor) -> Tensor:
    """Rotation matrices [..., 2, 2] for angles [...]."""
    c, s = torch.cos(yaw), torch.sin(yaw)
    return torch.stack([torch.stack([c, -s], -1), torch.stack([s, c], -1)], -2)


def compose(a_in_b: Tensor, c_in_a: Tensor) -> Tensor:
    """Pose of C in B from "A in B" and "C in A" (apply ``c_in_a`` first, then ``a_in_b``)."""
    _check_pose(a_in_b, "a_in_b")
    _check_pose(c_in_a, "c_in_a")
    xy = apply(a_in_b, c_in_a[..., :2])
    yaw = wrap_angle(a_in_b[..., 2] + c_in_a[..., 2])
    return torch.cat([xy, yaw.unsqueeze(-1)], -1)


def inverse(a_in_b: Tensor) -> Tensor:
    """Pose of B in A from "A in B"."""
    _check_pose(a_in_b, "a_in_b")
    yaw = a_in_b[..., 2]
    c, s = torch.cos(yaw), torch.sin(yaw)
    x, y = a_in_b[..., 0], a_in_b[..., 1]
    # -R^T t
    ix = -(c * x + s * y)
    iy = -(-s * x + c * y)
    return torch.stack([ix, iy, wrap_angle(-yaw)], -1)


def relative(a_in_w: Tensor, b_in_w: Tensor) -> Tensor:
    """Pose of A in B given both in a common world frame W: ``inverse(b_in_w) o a_in_w``."""
    return compose(inverse(b_in_w), a_in_w)


def apply(a_in_b: Tensor, points: Tensor) -> Tensor:
    """Map points [..., P, 2] or [..., 2] given in frame A into frame B.

    ``a_in_b`` has shape [..., 3] and must broadcast against the points' leading dimensions
    (for points [..., P, 2] the pose is unsqueezed over P automatically when ``points.dim() ==
    a_in_b.dim() + 1``).
    """
    _check_pose(a_in_b, "a_in_b")
    if points.shape[-1] != 2:
        raise DataError(f"points must have shape [..., 2], got {tuple(points.shape)}.")
    pose = a_in_b.unsqueeze(-2) if points.dim() == a_in_b.dim() + 1 else a_in_b
    yaw = pose[..., 2]
    c, s = torch.cos(yaw), torch.sin(yaw)
    px, py = points[..., 0], points[..., 1]
    return torch.stack([c * px - s * py + pose[..., 0], s * px + c * py + pose[..., 1]], -1)


def to_matrix(pose: Tensor) -> Tensor:
    """Homogeneous matrices [..., 3, 3] for poses [..., 3]."""
    _check_pose(pose)
    out = torch.zeros(*pose.shape[:-1], 3, 3, dtype=pose.dtype, device=pose.device)
    out[..., :2, :2] = rotation(pose[..., 2])
    out[..., :2, 2] = pose[..., :2]
    out[..., 2, 2] = 1.0
    return out


def from_matrix(matrix: Tensor) -> Tensor:
    """Poses [..., 3] from homogeneous matrices [..., 3, 3]."""
    yaw = torch.atan2(matrix[..., 1, 0], matrix[..., 0, 0])
    return torch.stack([matrix[..., 0, 2], matrix[..., 1, 2], yaw], -1)
