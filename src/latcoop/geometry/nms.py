"""Greedy rotated non-maximum suppression, vectorised over a padded batch.

Greedy NMS keeps box j (in descending score order) iff no *kept* box ranked above it overlaps it
by more than the threshold. That rule has exactly one solution, and the fixed-point iteration
``keep_j = not any_i<j (keep_i and S_ij)`` started from "keep all" reaches it in at most D steps
(after step t the first t ranks are final); in practice it stops after a handful of steps, for a
whole padded batch at once.

Only real candidates cost anything: the ranked columns are trimmed to the largest candidate count
in the batch, IoU is computed only for the ranked pairs ``i < j`` of real candidates whose
axis-aligned bounds can overlap enough, and the fixed point iterates over the (sparse) list of
suppressing pairs instead of a dense D x D matrix.
"""

from __future__ import annotations

import torch
from torch import Tensor

from latcoop.core.errors import DataError
from latcoop.geometry.iou import rotated_iou_candidates


def used_columns(mask: Tensor) -> int:
    """1 + the last column of mask [B, N] that is True in some row (0 if none)."""
    filled = mask.any(0).nonzero()
    return int(filled[-1]) + 1 if filled.numel() else 0


def _greedy_keep_pairs(source: Tensor, target: Tensor, valid: Tensor) -> Tensor:
    """Fixed point of greedy NMS over suppressing pairs given as flat indices into valid [B, D]:
    ``source`` (ranked above) overlaps ``target`` by more than the threshold."""
    flat_valid = valid.reshape(-1)
    keep = flat_valid.clone()
    if source.numel() == 0:
        return keep.view_as(valid)
    for _ in range(valid.shape[-1] + 1):
        hit = torch.zeros_like(flat_valid)
        hit[target[keep[source]]] = True
        new = flat_valid & ~hit
        if torch.equal(new, keep):
            break
        keep = new
    return keep.view_as(valid)


def batched_rotated_nms(boxes: Tensor, scores: Tensor, mask: Tensor, iou_threshold: float) -> Tensor:
    """Greedy rotated NMS over a padded batch.

    Args:
        boxes: [B, D, 5] (x, y, length, width, yaw).
        scores: [B, D].
        mask: [B, D] bool, True for real candidates (padding is never kept and never suppresses).
        iou_threshold: a box is suppressed by a kept higher-scored box with IoU strictly above this.

    Returns:
        keep [B, D] bool, aligned with the input order.
    """
    if (
        boxes.dim() != 3
        or boxes.shape[-1] != 5
        or scores.shape != boxes.shape[:2]
        or mask.shape != scores.shape
    ):
        raise DataError(
            f"batched_rotated_nms needs boxes [B, D, 5], scores [B, D] and mask [B, D]; got "
            f"{tuple(boxes.shape)}, {tuple(scores.shape)} and {tuple(mask.shape)}."
        )
    b, d = scores.shape
    if d == 0 or b == 0:
        return mask.clone()
    # Padding goes last; a stable sort makes ties resolve by original index.
    key = torch.where(mask, scores, torch.full_like(scores, -float("inf")))
    order = torch.sort(key, dim=1, descending=True, stable=True).indices
    sorted_valid = torch.gather(mask, 1, order)
    # Ranks past the last real candidate of every row are padding only: drop them.
    n = used_columns(sorted_valid)
    keep = torch.zeros_like(mask)
    if n == 0:
        return keep
    order, sorted_valid = order[:, :n], sorted_valid[:, :n]
    sorted_boxes = torch.gather(boxes, 1, order.unsqueeze(-1).expand(b, n, 5))
    # Ranked pairs i < j of real candidates, as flat indices into the [b, n] ranks.
    i, j = torch.triu_indices(n, n, 1, device=boxes.device)
    pairs = (sorted_valid[:, i] & sorted_valid[:, j]).nonzero(as_tuple=True)
    row = pairs[0]
    source, target = row * n + i[pairs[1]], row * n + j[pairs[1]]
    flat_boxes = sorted_boxes.reshape(b * n, 5)
    iou = rotated_iou_candidates(flat_boxes, source, target, min_iou=iou_threshold)
    overlap = iou > iou_threshold
    keep_sorted = _greedy_keep_pairs(source[overlap], target[overlap], sorted_valid)
    keep.scatter_(1, order, keep_sorted)
    return keep


def rotated_nms(boxes: Tensor, scores: Tensor, iou_threshold: float) -> Tensor:
    """Indices of the boxes [D, 5] kept by greedy rotated NMS, in descending score order."""
    if boxes.dim() != 2 or boxes.shape[-1] != 5 or scores.shape != boxes.shape[:1]:
        raise DataError(
            f"rotated_nms needs boxes [D, 5] and scores [D], got {tuple(boxes.shape)} and {tuple(scores.shape)}."
        )
    mask = torch.ones_like(scores, dtype=torch.bool)
    keep = batched_rotated_nms(boxes[None], scores[None], mask[None], iou_threshold)[0]
    order = torch.sort(scores, descending=True, stable=True).indices
    return order[keep[order]]
