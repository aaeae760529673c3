"""Rotated BEV boxes ``(x, y, length, width, yaw)``: corners, anchor encoding, pose transforms.

``length`` is the extent along the heading ``yaw``, ``width`` across it (docs/conventions.md).
Every function broadcasts over leading dimensions.
"""

from __future__ import annotations

import torch
from torch import Tensor

from latcoop.core.errors import DataError
from latcoop.geometry import se2

# Corner offsets in units of (length/2, width/2) in the box frame, counter-clockwise so that the
# polygon has positive signed area: front-left, rear-left, rear-right, front-right.
_CORNER_SIGNS = ((1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0))

BOX_DIM = 5
CODE_DIM = 6


def _check_boxes(boxes: Tensor, name: str = "boxes") -> None:
    if boxes.shape[-1] != BOX_DIM:
        raise DataError(
            f"{name} must have shape [..., 5] (x, y, length, width, yaw), got {tuple(boxes.shape)}."
        )


def corners(boxes: Tensor) -> Tensor:
    """Corners [..., 4, 2] of boxes [..., 5], counter-clockwise (positive signed area)."""
    _check_boxes(boxes)
    signs = boxes.new_tensor(_CORNER_SIGNS)  # [4, 2]
    half = boxes[..., 2:4].unsqueeze(-2) * 0.5  # [..., 1, 2]
    local = signs * half  # [..., 4, 2]
    yaw = boxes[..., 4].unsqueeze(-1)
    c, s = torch.cos(yaw), torch.sin(yaw)
    x = c * local[..., 0] - s * local[..., 1] + boxes[..., 0:1]
    y = s * local[..., 0] + c * local[..., 1] + boxes[..., 1:2]
    return torch.stack([x, y], -1)


def area(boxes: Tensor) -> Tensor:
    """Areas [...] of boxes [..., 5]."""
    _check_boxes(boxes)
    return boxes[..., 2] * boxes[..., 3]


def encode(boxes: Tensor, anchors: Tensor) -> Tensor:
    """Regression targets [..., 6] of ``boxes`` against ``anchors`` (both [..., 5], broadcast).

    Targets: ``dx, dy`` (centre offset divided by the anchor's diagonal), ``log(l/l_a)``,
    ``log(w/w_a)``, ``sin(yaw - yaw_a)``, ``cos(yaw - yaw_a)``.
    """
    _check_boxes(boxes)
    _check_boxes(anchors, "anchors")
    diag = torch.sqrt(anchors[..., 2] ** 2 + anchors[..., 3] ** 2)
    dyaw = boxes[..., 4] - anchors[..., 4]
    return torch.stack(
        [
            (boxes[..., 0] - anchors[..., 0]) / diag,
            (boxes[..., 1] - anchors[..., 1]) / diag,
            torch.log(boxes[..., 2] / anchors[..., 2]),
            torch.log(boxes[..., 3] / anchors[..., 3]),
            torch.sin(dyaw),
            torch.cos(dyaw),
        ],
        -1,
    )


def decode(codes: Tensor, anchors: Tensor) -> Tensor:
    """Boxes [..., 5] from regression codes [..., 6] and anchors [..., 5] (inverse of ``encode``).

    The heading is ``yaw_a + atan2(sin, cos)``, wrapped to [-pi, pi); sin/cos need not be
    normalised.
    """
    if codes.shape[-1] != CODE_DIM:
        raise DataError(f"box codes must have shape [..., 6], got {tuple(codes.shape)}.")
    _check_boxes(anchors, "anchors")
    diag = torch.sqrt(anchors[..., 2] ** 2 + anchors[..., 3] ** 2)
    yaw = se2.wrap_angle(anchors[..., 4] + torch.atan2(codes[..., 4], codes[..., 5]))
    return torch.stack(
        [
            codes[..., 0] * diag + anchors[..., 0],
            codes[..., 1] * diag + anchors[..., 1],
            torch.exp(codes[..., 2]) * anchors[..., 2],
            torch.exp(codes[..., 3]) * anchors[..., 3],
            yaw,
        ],
        -1,
    )


def transform_boxes(boxes: Tensor, pose: Tensor) -> Tensor:
    """Boxes [..., 5] given in frame A, expressed in frame B, where ``pose`` [..., 3] is A in B.

    For boxes [..., M, 5] with a pose [..., 3] (one fewer dimension), the pose applies to all M.
    """
    _check_boxes(boxes)
    if boxes.dim() == pose.dim() + 1:
        pose = pose.unsqueeze(-2)
    xy = se2.apply(pose, boxes[..., :2])
    yaw = se2.wrap_angle(boxes[..., 4] + pose[..., 2])
    return torch.cat([xy, boxes[..., 2:4], yaw.unsqueeze(-1)], -1)


transform = transform_boxes  # short alias
