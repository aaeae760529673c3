"""``late``: merge the ego's and its neighbours' detections with rotated NMS."""

from __future__ import annotations

from typing import Optional

import torch
from torch import Tensor, nn

from latcoop.core.errors import ConfigError
from latcoop.core.records import Detections
from latcoop.core.registry import register
from latcoop.geometry.nms import batched_rotated_nms

# Fixed pseudo-random weights per (grid size, dtype, device): the fingerprint of a received grid.
_FINGERPRINT_WEIGHTS: dict[tuple[int, torch.dtype, str], Tensor] = {}
# Bytes of grids gathered at once when checking that equal fingerprints mean equal grids.
_CHECK_BYTES = 8 << 20


def distinct_frames(frames: Tensor, rows: Optional[Tensor] = None) -> tuple[Tensor, Tensor]:
    """The distinct grids among ``frames[rows]`` (frames [N, ...], rows [R] indices, default all):
    ``(distinct [U], inverse [R])`` with ``frames[distinct[inverse]]`` equal to ``frames[rows]``
    element for element; ``distinct`` indexes ``frames``, in order of first occurrence in ``rows``.

    In a batch several egos receive the same neighbour frame (every vehicle hears the RSU and the
    other vehicles; consecutive times share k - 1 history frames); late fusion detects each once,
    as the sending agent does. Grids are grouped by a linear fingerprint and every group is then
    checked element for element; a (never expected) collision falls back to one row per frame.
    ``frames`` may be a strided view (e.g. of the batch's history): only distinct-candidate rows
    are ever gathered.
    """
    index = torch.arange(frames.shape[0], device=frames.device) if rows is None else rows
    n = index.shape[0]
    positions = torch.arange(n, device=frames.device)
    if n < 2:
        return index, positions
    flat = frames.reshape(frames.shape[0], -1)
    values = flat if flat.is_floating_point() else flat.float()  # the fingerprint's input only
    key = (values.shape[1], values.dtype, str(values.device))
    weights = _FINGERPRINT_WEIGHTS.get(key)
    if weights is None:
        gen = torch.Generator().manual_seed(0)
        weights = torch.rand(values.shape[1], generator=gen, dtype=torch.float64).to(values.device, values.dtype)
        weights = _FINGERPRINT_WEIGHTS.setdefault(key, weights)
    _, group = torch.unique((values @ weights)[index], return_inverse=True)
    first = torch.full((n,), n, dtype=torch.long, device=flat.device).scatter_reduce(0, group, positions, "amin")
    representative = first[group]  # the earliest row with the same fingerprint
    duplicate = (representative != positions).nonzero().squeeze(1)
    chunk = max(1, _CHECK_BYTES // max(1, flat.shape[1] * flat.element_size()))
    for start in range(0, duplicate.shape[0], chunk):  # chunks bound memory; each chunk is vectorised
        part = duplicate[start : start + chunk]
        if not torch.equal(flat[index[part]], flat[index[representative[part]]]):
            return index, positions
    kept = (representative == positions).nonzero().squeeze(1)
    slot = torch.zeros(n, dtype=torch.long, device=flat.device)
    slot[kept] = torch.arange(kept.shape[0], device=flat.device)
    return index[kept], slot[representative]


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
    uses_neighbours = True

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
