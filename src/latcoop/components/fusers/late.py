"""``late``: merge the ego's and its neighbours' detections with rotated NMS."""

from __future__ import annotations

import torch
from torch import Tensor, nn

from latcoop.errors import ConfigError
from latcoop.geometry.nms import batched_rotated_nms
from latcoop.registry import register
from latcoop.types import Detections


@register("fuser", "late")
class LateFuser(nn.Module):
    """Output-stage fusion: every agent detects on its own; the boxes meet in the ego's frame.

    All candidates (the ego's real detections and every present neighbour detection) go through one
    greedy rotated NMS per sample; survivors are returned sorted by descending score, padded to the
    largest count in the batch (at most ``max_detections``). No parameters.

    Args:
        iou_threshold: a box is dropped when a higher-scored kept box overlaps it with IoU above this.
        max_detections: cap on detections kept per sample (0 = no cap).
    """

    stage = "output"
    has_attention = False

    def __init__(self, iou_threshold: float = 0.15, max_detections: int = 100) -> None:
        super().__init__()
        if not 0.0 <= iou_threshold <= 1.0 or max_detections < 0:
            raise ConfigError(
                f"fuser late needs 0 <= iou_threshold <= 1 and max_detections >= 0, got "
                f"iou_threshold={iou_threshold}, max_detections={max_detections}."
            )
        self.iou_threshold = float(iou_threshold)
        self.max_detections = max_detections

    def forward(
        self, ego: Detections, neighbour_boxes: Tensor, neighbour_scores: Tensor, neighbour_mask: Tensor
    ) -> Detections:
        """ego Detections [B, D0, ...], neighbour_boxes [B, J, D, 5] (ego frame), neighbour_scores
        [B, J, D], neighbour_mask [B, J, D] bool -> merged Detections [B, D', ...]."""
        self._check(ego, neighbour_boxes, neighbour_scores, neighbour_mask)
        b = ego.boxes.shape[0]
        boxes = torch.cat([ego.boxes, neighbour_boxes.reshape(b, -1, 5)], dim=1)
        scores = torch.cat([ego.scores, neighbour_scores.reshape(b, -1)], dim=1)
        mask = torch.cat([ego.mask, neighbour_mask.reshape(b, -1)], dim=1)
        # padding must not poison the IoU (NaN/garbage); it is never kept anyway
        boxes = torch.where(
            mask[..., None], boxes, torch.tensor([0.0, 0.0, 1.0, 1.0, 0.0], dtype=boxes.dtype)
        )
        keep = batched_rotated_nms(boxes, scores, mask, self.iou_threshold)
        # compact: kept boxes first, by descending score (stable: ties keep their input order)
        key = torch.where(keep, scores, torch.full_like(scores, float("-inf")))
        order = torch.sort(key, dim=1, descending=True, stable=True).indices
        count = int(keep.sum(dim=1).max()) if b else 0
        if self.max_detections:
            count = min(count, self.max_detections)
        order = order[:, :count]
        return Detections(
            boxes=torch.gather(boxes, 1, order[..., None].expand(-1, -1, 5)),
            scores=torch.gather(scores, 1, order),
            mask=torch.gather(keep, 1, order),
        )

    @staticmethod
    def _check(ego: Detections, boxes: Tensor, scores: Tensor, mask: Tensor) -> None:
        b = ego.boxes.shape[0]
        ok = (
            ego.boxes.dim() == 3
            and ego.boxes.shape[-1] == 5
            and ego.scores.shape == ego.boxes.shape[:2]
            and ego.mask.shape == ego.scores.shape
            and boxes.dim() == 4
            and boxes.shape[0] == b
            and boxes.shape[-1] == 5
            and scores.shape == boxes.shape[:3]
            and mask.shape == scores.shape
            and mask.dtype == torch.bool
            and ego.mask.dtype == torch.bool
        )
        if not ok:
            raise ConfigError(
                "fuser late needs ego Detections (boxes [B, D0, 5], scores/mask [B, D0]) and neighbour "
                "boxes [B, J, D, 5], scores [B, J, D], bool mask [B, J, D]; got ego "
                f"{list(ego.boxes.shape)}/{list(ego.scores.shape)}/{list(ego.mask.shape)} and neighbours "
                f"{list(boxes.shape)}/{list(scores.shape)}/{list(mask.shape)} {mask.dtype}."
            )
