"""Rotated-box IoU in pure, vectorised torch.

Two convex quadrilaterals intersect in a convex polygon whose vertices are (a) corners of one box
inside the other and (b) crossings of their edges. We enumerate all 4 + 4 + 16 candidates per pair,
keep the valid ones, sort them by angle around their mean and take the shoelace area. Work is done
in float64 (IoU is used for assignment, NMS and metrics, not for gradients) and only for pairs whose
axis-aligned bounds overlap; other pairs are exactly 0.
"""

from __future__ import annotations

from typing import Optional

import torch
from torch import Tensor

from latcoop.core.errors import DataError
from latcoop.geometry.boxes import corners

# Candidate pairs processed at once: bounds memory (~3 KB of temporaries per pair).
_CHUNK = 1 << 16
# Tolerance, in metres, for "on the boundary counts as inside" and for edge-crossing parameters.
_EPS = 1e-9


def _cross(a: Tensor, b: Tensor) -> Tensor:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _inside(points: Tensor, quad: Tensor) -> Tensor:
    """points [P, K, 2] inside (or on) counter-clockwise quads [P, 4, 2] -> [P, K] bool."""
    edge = torch.roll(quad, -1, dims=1) - quad  # [P, 4, 2]
    rel = points[:, :, None, :] - quad[:, None, :, :]  # [P, K, 4, 2]
    cross = _cross(edge[:, None], rel)  # [P, K, 4]
    length = edge.norm(dim=-1)[:, None]  # signed distance = cross / |edge|
    return (cross >= -_EPS * length).all(-1)


def _edge_crossings(qa: Tensor, qb: Tensor) -> tuple[Tensor, Tensor]:
    """All 16 edge-edge crossings of quads [P, 4, 2] -> points [P, 16, 2], valid [P, 16]."""
    p = qa[:, :, None, :]  # [P, 4, 1, 2]
    r = (torch.roll(qa, -1, dims=1) - qa)[:, :, None, :]
    q = qb[:, None, :, :]  # [P, 1, 4, 2]
    s = (torch.roll(qb, -1, dims=1) - qb)[:, None, :, :]
    denom = _cross(r, s)  # [P, 4, 4]
    qp = q - p
    parallel = denom.abs() < 1e-12
    safe = torch.where(parallel, torch.ones_like(denom), denom)
    t = _cross(qp, s) / safe
    u = _cross(qp, r) / safe
    tol = 1e-9
    valid = (~parallel) & (t >= -tol) & (t <= 1 + tol) & (u >= -tol) & (u <= 1 + tol)
    points = p + t.unsqueeze(-1) * r
    return points.reshape(-1, 16, 2), valid.reshape(-1, 16)


def _polygon_area(points: Tensor, valid: Tensor) -> Tensor:
    """Area of the convex hull-ordered valid points [P, K, 2] (valid [P, K]) -> [P]."""
    count = valid.sum(-1, keepdim=True).clamp(min=1)
    centre = (points * valid.unsqueeze(-1)).sum(1) / count  # [P, 2]
    rel = points - centre[:, None]
    angle = torch.atan2(rel[..., 1], rel[..., 0])
    angle = torch.where(valid, angle, torch.full_like(angle, 10.0))  # invalid ones sort last
    order = angle.argsort(dim=1)
    rel = torch.gather(rel, 1, order.unsqueeze(-1).expand_as(rel))
    valid = torch.gather(valid, 1, order)
    # Replace invalid trailing points with the first one: the closing edge is then the edge from the
    # last valid point back to the first, and the repeats contribute zero.
    rel = torch.where(valid.unsqueeze(-1), rel, rel[:, :1])
    area2 = _cross(rel, torch.roll(rel, -1, dims=1)).sum(-1)
    return 0.5 * area2.abs() * (valid.sum(-1) >= 3)


def intersection_area_pairs(a: Tensor, b: Tensor) -> Tensor:
    """Intersection areas [P] of box pairs a [P, 5], b [P, 5] (float64)."""
    qa, qb = corners(a.double()), corners(b.double())
    a_in_b = _inside(qa, qb)
    b_in_a = _inside(qb, qa)
    cross_pts, cross_valid = _edge_crossings(qa, qb)
    points = torch.cat([qa, qb, cross_pts], 1)  # [P, 24, 2]
    valid = torch.cat([a_in_b, b_in_a, cross_valid], 1)
    return _polygon_area(points, valid)


def rotated_iou_pairs(a: Tensor, b: Tensor) -> Tensor:
    """Element-wise IoU [P] of box pairs a [P, 5] and b [P, 5], in a's dtype."""
    if a.shape != b.shape or a.dim() != 2 or a.shape[-1] != 5:
        raise DataError(
            f"rotated_iou_pairs needs two [P, 5] box tensors of the same shape, got {tuple(a.shape)} "
            f"and {tuple(b.shape)}."
        )
    out = a.new_zeros(a.shape[0], dtype=torch.float64)
    for start in range(0, a.shape[0], _CHUNK):  # chunks bound memory; each chunk is vectorised
        sa, sb = a[start : start + _CHUNK], b[start : start + _CHUNK]
        inter = intersection_area_pairs(sa, sb)
        union = sa[:, 2].double() * sa[:, 3] + sb[:, 2].double() * sb[:, 3] - inter
        out[start : start + _CHUNK] = inter / union.clamp(min=1e-12)
    return out.to(a.dtype if a.is_floating_point() else torch.float32)


def _aabb(boxes: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """Axis-aligned bounds (x0, y0, x1, y1) of rotated boxes [..., 5]."""
    c, s = torch.cos(boxes[..., 4]).abs(), torch.sin(boxes[..., 4]).abs()
    hx = 0.5 * (c * boxes[..., 2] + s * boxes[..., 3])
    hy = 0.5 * (s * boxes[..., 2] + c * boxes[..., 3])
    return boxes[..., 0] - hx, boxes[..., 1] - hy, boxes[..., 0] + hx, boxes[..., 1] + hy


def _near(
    a_bounds: tuple[Tensor, Tensor, Tensor, Tensor],
    b_bounds: tuple[Tensor, Tensor, Tensor, Tensor],
    a_area: Tensor,
    b_area: Tensor,
    min_iou: float,
) -> Tensor:
    """Pairs (broadcast) whose axis-aligned bounds overlap and, for ``min_iou > 0``, whose IoU upper
    bound reaches ``min_iou`` (see ``rotated_iou``)."""
    ax0, ay0, ax1, ay1 = a_bounds
    bx0, by0, bx1, by1 = b_bounds
    slack = 1e-6  # touching bounds still count (their IoU is 0 anyway, but stay exact)
    ix = torch.minimum(ax1, bx1) - torch.maximum(ax0, bx0)
    iy = torch.minimum(ay1, by1) - torch.maximum(ay0, by0)
    near = (ix >= -slack) & (iy >= -slack)
    if min_iou > 0:
        inter_bound = ix.clamp(min=0) * iy.clamp(min=0)
        union_bound = a_area + b_area - inter_bound
        near = near & (inter_bound >= (min_iou - slack) * union_bound.clamp(min=1e-12))
    return near


def rotated_iou(a: Tensor, b: Tensor, pair_mask: Optional[Tensor] = None, min_iou: float = 0.0) -> Tensor:
    """IoU matrix [..., N, M] of rotated boxes a [..., N, 5] and b [..., M, 5].

    Leading dimensions must match (e.g. a batch). Polygons are clipped only for candidate pairs:
    pairs whose axis-aligned bounds do not overlap are exactly 0, and so are pairs where the
    optional ``pair_mask`` [..., N, M] (broadcastable) is False (e.g. padding).

    ``min_iou > 0`` is a speed-up for callers that only compare IoU against thresholds >=
    ``min_iou`` (assignment, NMS, AP matching): pairs whose upper bound (the IoU computed with the
    intersection of the axis-aligned bounds, which contains the true intersection) is below
    ``min_iou`` are returned as 0 instead of their true (smaller than ``min_iou``) value.
    """
    if a.shape[-1] != 5 or b.shape[-1] != 5 or a.shape[:-2] != b.shape[:-2] or a.dim() < 2:
        raise DataError(
            f"rotated_iou needs boxes a [..., N, 5] and b [..., M, 5] with equal leading dims, got "
            f"{tuple(a.shape)} and {tuple(b.shape)}."
        )
    ea, eb = a.unsqueeze(-2), b.unsqueeze(-3)  # [..., N, 1, 5], [..., 1, M, 5]
    near = _near(_aabb(ea), _aabb(eb), ea[..., 2] * ea[..., 3], eb[..., 2] * eb[..., 3], min_iou)
    if pair_mask is not None:
        near = near & pair_mask
    shape = near.shape
    out = torch.zeros(shape, dtype=a.dtype, device=a.device)
    if near.any():
        pa = ea.expand(*shape, 5)[near]
        pb = eb.expand(*shape, 5)[near]
        out[near] = rotated_iou_pairs(pa, pb).to(out.dtype)
    return out


def rotated_iou_candidates(boxes: Tensor, first: Tensor, second: Tensor, min_iou: float = 0.0) -> Tensor:
    """IoU [P] of the pairs ``(boxes[first[p]], boxes[second[p]])`` of boxes [N, 5], in boxes' dtype.

    The same values as the matching entries of ``rotated_iou`` (same bounds test, same ``min_iou``
    semantics, same clipping), for a list of pairs instead of a dense matrix: per-box bounds are
    computed once and only the listed pairs are tested.
    """
    if boxes.dim() != 2 or boxes.shape[-1] != 5 or first.shape != second.shape or first.dim() != 1:
        raise DataError(
            f"rotated_iou_candidates needs boxes [N, 5] and two index tensors [P], got "
            f"{tuple(boxes.shape)}, {tuple(first.shape)} and {tuple(second.shape)}."
        )
    bounds = _aabb(boxes)
    area = boxes[:, 2] * boxes[:, 3]
    near = _near(
        tuple(v[first] for v in bounds), tuple(v[second] for v in bounds), area[first], area[second], min_iou
    )
    out = torch.zeros(first.shape, dtype=boxes.dtype, device=boxes.device)
    if near.any():
        hit = near.nonzero().squeeze(1)
        out[hit] = rotated_iou_pairs(boxes[first[hit]], boxes[second[hit]]).to(out.dtype)
    return out
