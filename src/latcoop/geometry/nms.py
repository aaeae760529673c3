"""Greedy rotated non-maximum suppression, vectorised through the IoU matrix.

Greedy NMS keeps box j (in descending score order) iff no *kept* box ranked above it overlaps it
by more than the threshold. That rule has exactly one solution, and the fixed-point iteration
``keep_j = not any_i<j (keep_i and S_ij)`` started from "keep all" reaches it in at most D steps
(after step t the first t ranks are final); in practice it stops after a handful of matrix
products, for a whole padded batch at once.
"""

from __future__ import annotations

import torch
from torch import Tensor

from latcoop.errors import DataError
from latcoop.geometry.iou import rotated_iou


def _greedy_keep(suppress: Tensor, valid: Tensor) -> Tensor:
    """Fixed point of greedy NMS. suppress [B, D, D] (i above j overlaps j), valid [B, D]."""
    keep = valid.clone()
    s = suppress.to(torch.float32)
    for _ in range(suppress.shape[-1] + 1):
        hit = torch.bmm(keep.to(torch.float32).unsqueeze(1), s).squeeze(1) > 0
        new = valid & ~hit
        if torch.equal(new, keep):
            break
        keep = new
    return keep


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
    if d == 0:
        return mask.clone()
    # Padding goes last; a stable sort makes ties resolve by original index.
    key = torch.where(mask, scores, torch.full_like(scores, -float("inf")))
    order = torch.sort(key, dim=1, descending=True, stable=True).indices
    sorted_boxes = torch.gather(boxes, 1, order.unsqueeze(-1).expand(b, d, 5))
    sorted_valid = torch.gather(mask, 1, order)
    above = torch.ones(d, d, dtype=torch.bool, device=boxes.device).triu(1)  # i ranked above j
    pairs = above & sorted_valid.unsqueeze(-1) & sorted_valid.unsqueeze(-2)
    iou = rotated_iou(sorted_boxes, sorted_boxes, pair_mask=pairs, min_iou=iou_threshold)
    suppress = (iou > iou_threshold) & pairs
    keep_sorted = _greedy_keep(suppress, sorted_valid)
    keep = torch.zeros_like(mask)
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
