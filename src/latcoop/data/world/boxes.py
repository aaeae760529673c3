"""Oriented-box helpers in numpy: corners, frame changes and a vectorised overlap test.

Boxes are rows ``(x, y, length, width, yaw)`` (docs/conventions.md); extra columns are ignored.
"""

from __future__ import annotations

import numpy as np


def wrap(angle: np.ndarray) -> np.ndarray:
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


def corners(boxes: np.ndarray) -> np.ndarray:
    """Footprint corners [..., 4, 2] (counter-clockwise) of boxes [..., >=5]."""
    x, y, length, width, yaw = (boxes[..., i] for i in range(5))
    c, s = np.cos(yaw), np.sin(yaw)
    hl, hw = length / 2, width / 2
    local = np.stack([np.stack([hl, hw], -1), np.stack([-hl, hw], -1), np.stack([-hl, -hw], -1), np.stack([hl, -hw], -1)], -2)
    gx = c[..., None] * local[..., 0] - s[..., None] * local[..., 1] + x[..., None]
    gy = s[..., None] * local[..., 0] + c[..., None] * local[..., 1] + y[..., None]
    return np.stack([gx, gy], -1)


def points_in_boxes(points: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Bool [N, P]: point p [P, 2] lies in (or on the edge of) box n [N, >=5]."""
    d = points[None, :, :] - boxes[:, None, :2]  # [N, P, 2]
    c, s = np.cos(boxes[:, 4])[:, None], np.sin(boxes[:, 4])[:, None]
    along, across = c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]
    return (np.abs(along) <= boxes[:, 2:3] / 2) & (np.abs(across) <= boxes[:, 3:4] / 2)


def to_frame(boxes: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Express world boxes [..., 5] in the frame whose world pose is ``pose`` (x, y, yaw)."""
    c, s = np.cos(pose[..., 2]), np.sin(pose[..., 2])
    px = boxes[..., 0] - _expand(pose[..., 0], boxes)
    py = boxes[..., 1] - _expand(pose[..., 1], boxes)
    cc, ss = _expand(c, boxes), _expand(s, boxes)
    out = boxes.copy()
    out[..., 0] = cc * px + ss * py
    out[..., 1] = -ss * px + cc * py
    out[..., 4] = wrap(boxes[..., 4] - _expand(pose[..., 2], boxes))
    return out


def _expand(value: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Broadcast a per-pose value over the box axis of ``boxes`` [..., N, 5]."""
    value = np.asarray(value)
    return value[..., None] if value.ndim == boxes.ndim - 2 else value


def relative_pose(a_in_w: np.ndarray, b_in_w: np.ndarray) -> np.ndarray:
    """Pose of frame A in frame B from both world poses [..., 3]."""
    c, s = np.cos(b_in_w[..., 2]), np.sin(b_in_w[..., 2])
    dx, dy = a_in_w[..., 0] - b_in_w[..., 0], a_in_w[..., 1] - b_in_w[..., 1]
    return np.stack([c * dx + s * dy, -s * dx + c * dy, wrap(a_in_w[..., 2] - b_in_w[..., 2])], -1)


def overlap_matrix(a: np.ndarray, b: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """[Na, Nb] bool: footprints of ``a`` and ``b`` (each grown by ``margin`` on all sides) overlap.

    Separating-axis test on the 4 edge normals of each pair; touching counts as no overlap.
    """
    grow = np.array([0, 0, 2 * margin, 2 * margin, 0], dtype=np.float64)
    ca = corners(a[:, :5] + grow)  # [Na, 4, 2]
    cb = corners(b[:, :5] + grow)
    axes_a = np.stack([np.cos(a[:, 4]), np.sin(a[:, 4])], -1), np.stack([-np.sin(a[:, 4]), np.cos(a[:, 4])], -1)
    axes_b = np.stack([np.cos(b[:, 4]), np.sin(b[:, 4])], -1), np.stack([-np.sin(b[:, 4]), np.cos(b[:, 4])], -1)
    separated = np.zeros((len(a), len(b)), dtype=bool)
    for axis, owner in [(axes_a[0], "a"), (axes_a[1], "a"), (axes_b[0], "b"), (axes_b[1], "b")]:
        # project every corner of both sets onto the axis of each a-box (or b-box)
        if owner == "a":
            pa = np.einsum("nkd,nd->nk", ca, axis)[:, None, :]  # [Na, 1, 4]
            pb = np.einsum("mkd,nd->nmk", cb, axis)  # [Na, Nb, 4]
        else:
            pa = np.einsum("nkd,md->nmk", ca, axis)  # [Na, Nb, 4]
            pb = np.einsum("mkd,md->mk", cb, axis)[None, :, :]  # [1, Nb, 4]
        separated |= (pa.max(-1) <= pb.min(-1)) | (pb.max(-1) <= pa.min(-1))
    return ~separated
