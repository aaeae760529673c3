"""Collation of synthetic samples into exactly ``latcoop.core.records.CollabBatch``."""

from __future__ import annotations

from typing import Optional

import torch

from latcoop.core.errors import DataError
from latcoop.core.records import CollabBatch

_STACKED = ("ego_bev", "history_bev", "history_pose", "tau", "neighbour_mask", "current_bev", "current_pose")


def _pad(tensors: list[torch.Tensor], masks: list[torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
    """Stack box tensors [..., M_i, 5] padded with zeros (mask False) to the largest M_i."""
    size = max(t.shape[-2] for t in tensors)
    boxes = torch.zeros(len(tensors), *tensors[0].shape[:-2], size, 5)
    mask = torch.zeros(len(tensors), *masks[0].shape[:-1], size, dtype=torch.bool)
    for b, (t, m) in enumerate(zip(tensors, masks, strict=True)):  # collation, not a forward pass
        boxes[b, ..., : t.shape[-2], :] = t
        mask[b, ..., : m.shape[-1]] = m
    return boxes, mask


def _stack_optional(samples: list[dict], key: str) -> Optional[torch.Tensor]:
    """Stack an optional field, or None when any sample lacks it."""
    values = [s.get(key) for s in samples]
    return torch.stack(values) if all(v is not None for v in values) else None


def collate(samples: list[dict]) -> CollabBatch:
    """Stack samples from ``SyntheticCollabDataset`` into a CollabBatch (boxes padded per batch)."""
    if not samples:
        raise DataError("collate got an empty list of samples.")
    shapes = {tuple(s["history_bev"].shape) for s in samples}
    if len(shapes) > 1:
        raise DataError(f"Samples of one batch must share history shapes [J, k, Z, H, W]; got {sorted(shapes)}.")
    stacked = {key: torch.stack([s[key] for s in samples]) for key in _STACKED}
    gt_boxes, gt_mask = _pad([s["gt_boxes"] for s in samples], [s["gt_mask"] for s in samples])
    hist_boxes, hist_mask = _pad([s["history_gt_boxes"] for s in samples], [s["history_gt_mask"] for s in samples])
    meta = {
        "scene": torch.tensor([s["meta"]["scene"] for s in samples]),
        "t": torch.tensor([s["meta"]["t"] for s in samples]),
        "ego": torch.tensor([s["meta"]["ego"] for s in samples]),
        "neighbours": torch.stack([torch.as_tensor(s["meta"]["neighbours"]) for s in samples]),
        "index": torch.tensor([s["meta"]["index"] for s in samples]),
        "split": [s["meta"]["split"] for s in samples],
    }
    return CollabBatch(
        **stacked,
        motion_mask=_stack_optional(samples, "motion_mask"),
        motion_flow=_stack_optional(samples, "motion_flow"),
        forward_motion=_stack_optional(samples, "forward_motion"),
        history_key=_stack_optional(samples, "history_key"),
        history_age=_stack_optional(samples, "history_age"),
        current_key=_stack_optional(samples, "current_key"),
        gt_boxes=gt_boxes,
        gt_mask=gt_mask,
        history_gt_boxes=hist_boxes,
        history_gt_mask=hist_mask,
        meta=meta,
    )
