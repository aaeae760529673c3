# Over 300 lines: one metric; matching, AP, distance bins and the bootstrap interval share its states.
"""BEV average precision for rotated boxes (single class), as a DDP-safe ``torchmetrics.Metric``.

Protocol (docs/metrics.md): rotated BEV IoU; in every frame, detections are taken in descending
score order and each one matches the still-unmatched ground-truth box of highest IoU, a true
positive if that IoU is >= the threshold; all-point interpolated AP (the precision envelope
integrated over every recall step). Ranking is global over the split by default, or frame by frame
(``sort="frame"``, the OpenCOOD default, reported for comparison). Frames without detections still
count their ground truth as misses.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal, Optional

import torch
import torch.distributed as dist
from torch import Tensor, nn
from torchmetrics import Metric
from torchmetrics.utilities import dim_zero_cat

from latcoop.core.errors import ConfigError, DataError
from latcoop.core.records import Detections
from latcoop.geometry.iou import rotated_iou

SortMode = Literal["global", "frame"]


def match_detections(
    boxes: Tensor, scores: Tensor, mask: Tensor, gt_boxes: Tensor, gt_mask: Tensor, thresholds: Tensor
) -> tuple[Tensor, Tensor, Tensor]:
    """Greedy score-sorted matching of a padded batch.

    Returns ``(order, sorted_valid, tp)``: ``order`` [B, D] the per-frame score order of the
    detections, ``sorted_valid`` [B, D] their mask in that order and ``tp`` [B, D, T] bool
    (true positive at each threshold), also in that order.
    """
    return _greedy_match(boxes, scores, mask, gt_boxes, gt_mask, thresholds)[:3]


def match_outcomes(
    boxes: Tensor, scores: Tensor, mask: Tensor, gt_boxes: Tensor, gt_mask: Tensor, threshold: float
) -> tuple[Tensor, Tensor]:
    """The AP matching at one IoU threshold, in the detections' own order (pictures colour by it).

    Returns ``(tp, found)``: ``tp`` [B, D] bool, True for a detection that is a true positive (a
    real detection that is not one is a false positive), and ``found`` [B, M] bool, True for a
    ground-truth box some detection matched (a real box that is not found is a miss).
    """
    order, _, tp, matched = _greedy_match(boxes, scores, mask, gt_boxes, gt_mask, torch.tensor([float(threshold)]))
    in_order = torch.zeros_like(mask, dtype=torch.bool).scatter(1, order, tp[..., 0])
    return in_order & mask, matched[:, 0] & gt_mask


def _greedy_match(
    boxes: Tensor, scores: Tensor, mask: Tensor, gt_boxes: Tensor, gt_mask: Tensor, thresholds: Tensor
) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """``match_detections`` plus ``matched`` [B, T, M]: which ground-truth boxes were matched."""
    b, d = scores.shape
    t, m = thresholds.numel(), gt_boxes.shape[1]
    key = torch.where(mask, scores, torch.full_like(scores, -float("inf")))
    order = torch.sort(key, dim=1, descending=True, stable=True).indices
    sorted_boxes = torch.gather(boxes, 1, order.unsqueeze(-1).expand(b, d, 5))
    sorted_valid = torch.gather(mask, 1, order)
    tp = torch.zeros(b, d, t, dtype=torch.bool, device=scores.device)
    matched = torch.zeros(b, t, m, dtype=torch.bool, device=scores.device)
    if m == 0 or d == 0:
        return order, sorted_valid, tp, matched
    pairs = sorted_valid.unsqueeze(-1) & gt_mask.unsqueeze(1)
    iou = rotated_iou(
        sorted_boxes, gt_boxes.to(sorted_boxes.dtype), pair_mask=pairs, min_iou=float(thresholds.min())
    )  # [B, D, M]
    iou = torch.where(gt_mask.unsqueeze(1), iou, torch.full_like(iou, -1.0))
    thr = thresholds.to(iou.dtype)
    for rank in range(d):  # greedy matching is sequential in score rank; batch and thresholds are not
        cand = iou[:, rank].unsqueeze(1).expand(b, t, m)
        cand = torch.where(matched, torch.full_like(cand, -1.0), cand)
        best, idx = cand.max(-1)  # [B, T]
        hit = (best >= thr) & sorted_valid[:, rank].unsqueeze(1)
        tp[:, rank] = hit
        matched |= torch.nn.functional.one_hot(idx, m).bool() & hit.unsqueeze(-1)
    return order, sorted_valid, tp, matched


def average_precision(tp: Tensor, n_gt: int) -> Tensor:
    """All-point interpolated AP of ranked true-positive flags ``tp`` [K] (ranked best first)."""
    if n_gt <= 0 or tp.numel() == 0:
        return torch.zeros((), dtype=torch.float64, device=tp.device)
    tp = tp.to(torch.float64)
    tp_cum = tp.cumsum(0)
    fp_cum = (1 - tp).cumsum(0)
    recall = tp_cum / n_gt
    precision = tp_cum / (tp_cum + fp_cum)
    zero, one = recall.new_zeros(1), recall.new_ones(1)
    mrec = torch.cat([zero, recall, one])
    mpre = torch.cat([zero, precision, zero])
    # precision envelope: best precision at any recall at least this high
    mpre = mpre.flip(0).cummax(0).values.flip(0)
    return ((mrec[1:] - mrec[:-1]) * mpre[1:]).sum()


def _empty(state) -> bool:
    """Whether a "cat" state holds nothing: a list before DDP sync, a tensor after."""
    return (isinstance(state, list) and not state) or (torch.is_tensor(state) and state.numel() == 0)


class BEVAveragePrecision(Metric):
    """Single-class rotated BEV AP at several IoU thresholds.

    Args:
        iou_thresholds: IoU at which a match counts as a true positive (>=).
        sort: ``"global"`` ranks all detections of the split together (default);
            ``"frame"`` keeps each frame's detections together in frame order (OpenCOOD style).

    ``update(det, gt_boxes [B, M, 5], gt_mask [B, M])``; ``compute()`` returns
    ``{"ap@0.3": ..., "ap@0.5": ..., "ap@0.7": ...}`` (one key per threshold, values in [0, 1]).
    """

    is_differentiable = False
    higher_is_better = True
    full_state_update = False

    def __init__(
        self,
        iou_thresholds: Sequence[float] = (0.3, 0.5, 0.7),
        sort: SortMode = "global",
        distance_bins: Optional[Sequence[float]] = None,
        **kwargs,
    ) -> None:
        super().__init__(**kwargs)
        thresholds = [float(x) for x in iou_thresholds]
        if not thresholds or any(not 0.0 < x <= 1.0 for x in thresholds):
            raise ConfigError(f"BEV AP iou_thresholds must be values in (0, 1], got {list(iou_thresholds)}.")
        if sort not in ("global", "frame"):
            raise ConfigError(f"BEV AP sort must be 'global' or 'frame', got {sort!r}.")
        self.iou_thresholds = thresholds
        self.sort = sort
        # Never reset (torchmetrics' forward resets states mid-epoch): keys need only be unique, increasing.
        self._frames_seen = 0
        self.add_state("scores", default=[], dist_reduce_fx="cat")
        self.add_state("tp", default=[], dist_reduce_fx="cat")
        self.add_state("frame", default=[], dist_reduce_fx="cat")
        self.add_state("n_gt", default=[], dist_reduce_fx="cat")
        # the scene of every detection and frame, when update is given one (test): the bootstrap interval
        self.add_state("det_group", default=[], dist_reduce_fx="cat")
        self.add_state("gt_group", default=[], dist_reduce_fx="cat")
        # AP by distance from the ego: boxes (detections and ground truth alike) whose centre lies at
        # a Euclidean distance in [edge_i, edge_i+1) m, the last bin open-ended, each bin matched alone.
        edges = [float(x) for x in (distance_bins or [])]
        if edges and (edges[0] != 0.0 or any(b <= a for a, b in zip(edges[:-1], edges[1:], strict=True))):
            raise ConfigError(f"metric.distance_bins must start at 0 and increase (metres), e.g. [0, 10, 20, 32]; got {edges}.")
        self.distance_edges = edges
        for i in range(len(edges)):
            for name in ("scores", "tp", "frame", "n_gt"):
                self.add_state(f"{name}_bin{i}", default=[], dist_reduce_fx="cat")

    def bin_labels(self) -> list[str]:
        """'0-10m', '10-20m', ..., 'Xm+' for the open last bin."""
        e = self.distance_edges
        return [f"{a:g}-{b:g}m" for a, b in zip(e[:-1], e[1:], strict=True)] + ([f"{e[-1]:g}m+"] if e else [])

    def protocol(self) -> dict:
        """What this metric measures, to be recorded with every result."""
        return {
            "metric": "bev_ap",
            "classes": "single (vehicle)",
            "iou": "rotated BEV IoU",
            "iou_thresholds": list(self.iou_thresholds),
            "match_rule": "greedy by descending score; best-IoU unmatched GT; TP if IoU >= threshold",
            "interpolation": "all-point (VOC 2010+)",
            "sort": self.sort,
            "empty_frames": "counted: their ground truth are misses",
            "distance_bins_m": list(self.distance_edges),
        }

    def _frame_offset(self) -> int:
        # Frames of different ranks must not share keys, or "frame" sort would interleave them.
        rank = dist.get_rank() if dist.is_available() and dist.is_initialized() else 0
        return rank << 40

    def update(self, det: Detections, gt_boxes: Tensor, gt_mask: Tensor, frame_ids: Optional[Tensor] = None,
               groups: Optional[Tensor] = None) -> None:
        """Match one batch of detections against its ground truth and store the ranked flags.

        ``frame_ids`` [B] (optional, e.g. the dataset's sample indices) key the frames for
        ``sort="frame"``; with them the frame order, and so the AP, is the same however the split is
        sharded over DDP ranks. Without them frames are keyed by arrival order on each rank.
        ``groups`` [B] (optional, e.g. the scene of each frame) adds a bootstrap interval over
        groups to ``compute`` (``ap@<iou>_lo`` / ``_hi``, global sort only; ``latcoop.evaluation.bootstrap``).
        """
        boxes, scores, mask = det.boxes, det.scores, det.mask.bool()
        b = gt_boxes.shape[0]
        if (
            boxes.dim() != 3
            or boxes.shape[-1] != 5
            or scores.shape != boxes.shape[:2]
            or mask.shape != scores.shape
            or boxes.shape[0] != b
        ):
            raise DataError(
                f"BEVAveragePrecision.update needs detections boxes [B, D, 5], scores [B, D], mask [B, D] "
                f"matching gt_boxes {tuple(gt_boxes.shape)}; got boxes {tuple(boxes.shape)}, scores "
                f"{tuple(scores.shape)}, mask {tuple(mask.shape)}."
            )
        if gt_boxes.dim() != 3 or gt_boxes.shape[-1] != 5 or gt_mask.shape != gt_boxes.shape[:2]:
            raise DataError(
                f"BEVAveragePrecision.update needs gt_boxes [B, M, 5] and gt_mask [B, M]; got "
                f"{tuple(gt_boxes.shape)} and {tuple(gt_mask.shape)}."
            )
        gt_mask = gt_mask.bool()
        thresholds = torch.tensor(self.iou_thresholds, device=scores.device)
        order, valid, tp = match_detections(
            boxes.detach(), scores.detach(), mask, gt_boxes, gt_mask, thresholds
        )
        if frame_ids is None:
            frame = self._frame_offset() + self._frames_seen + torch.arange(b, device=scores.device)
        elif tuple(frame_ids.shape) == (b,):
            frame = frame_ids.to(device=scores.device, dtype=torch.long)
        else:
            raise DataError(f"BEVAveragePrecision.update needs frame_ids [B] = [{b}], got {tuple(frame_ids.shape)}.")
        self._frames_seen += b
        self._store("", scores, order, valid, tp, frame, gt_mask)
        if groups is not None:
            groups = torch.as_tensor(groups, device=scores.device).long().view(b)
            self.det_group.append(groups.unsqueeze(1).expand_as(valid)[valid])
            self.gt_group.append(groups)
        if self.distance_edges:
            edges = torch.tensor([*self.distance_edges, float("inf")], device=scores.device, dtype=boxes.dtype)
            det_bin = torch.bucketize(boxes[..., :2].detach().norm(dim=-1), edges, right=True) - 1
            gt_bin = torch.bucketize(gt_boxes[..., :2].norm(dim=-1).to(boxes.dtype), edges, right=True) - 1
            for i in range(len(self.distance_edges)):
                in_mask, in_gt = mask & (det_bin == i), gt_mask & (gt_bin == i)
                order_i, valid_i, tp_i = match_detections(boxes.detach(), scores.detach(), in_mask, gt_boxes, in_gt, thresholds)
                self._store(f"_bin{i}", scores, order_i, valid_i, tp_i, frame, in_gt)

    def _store(self, suffix: str, scores, order, valid, tp, frame, gt_mask) -> None:
        getattr(self, f"scores{suffix}").append(torch.gather(scores.detach(), 1, order)[valid].to(torch.float64))
        getattr(self, f"tp{suffix}").append(tp[valid].to(torch.uint8))
        getattr(self, f"frame{suffix}").append(frame.unsqueeze(1).expand_as(valid)[valid])
        getattr(self, f"n_gt{suffix}").append(gt_mask.sum(1))

    def frames(self) -> Tensor:
        """How many ego frames were seen since the last reset (over every DDP rank once synced)."""
        return torch.tensor(0.0 if _empty(self.n_gt) else float(dim_zero_cat(self.n_gt).numel()), device=self.device)

    def compute(self) -> dict[str, Tensor]:
        """AP per threshold over everything seen since the last reset; with distance bins also
        ``ap@<iou>/<bin>`` and the bin's ground-truth count ``gt/<bin>``."""
        out = self._average_precisions("")
        if not _empty(self.gt_group) and self.sort == "global":
            out.update(self._intervals())
        for i, label in enumerate(self.bin_labels()):
            for key, value in self._average_precisions(f"_bin{i}").items():
                out[f"{key}/{label}"] = value
            n_gt = getattr(self, f"n_gt_bin{i}")
            out[f"gt/{label}"] = torch.zeros((), device=self.device) if _empty(n_gt) else dim_zero_cat(n_gt).sum().to(torch.float32)
        return out

    def _average_precisions(self, suffix: str) -> dict[str, Tensor]:
        n_t = len(self.iou_thresholds)
        n_gt_state = getattr(self, f"n_gt{suffix}")
        if _empty(n_gt_state):
            return {self._key(x): torch.zeros((), device=self.device) for x in self.iou_thresholds}
        scores, frame = dim_zero_cat(getattr(self, f"scores{suffix}")), dim_zero_cat(getattr(self, f"frame{suffix}"))
        tp = dim_zero_cat(getattr(self, f"tp{suffix}")).reshape(-1, n_t)
        n_gt = int(dim_zero_cat(n_gt_state).sum())
        rank = torch.sort(scores, descending=True, stable=True).indices
        if self.sort == "frame":  # frames in order, each frame's detections by score
            rank = rank[torch.sort(frame[rank], stable=True).indices]
        tp = tp[rank]
        return {
            self._key(x): average_precision(tp[:, i], n_gt).to(torch.float32)
            for i, x in enumerate(self.iou_thresholds)
        }

    def _intervals(self) -> dict[str, Tensor]:
        """The 95 % bootstrap interval of every AP over the groups update was given."""
        from latcoop.evaluation.bootstrap import ap_interval

        n_t = len(self.iou_thresholds)
        scores, group = dim_zero_cat(self.scores), dim_zero_cat(self.det_group)
        tp = dim_zero_cat(self.tp).reshape(-1, n_t)
        rank = torch.sort(scores, descending=True, stable=True).indices
        out = {}
        for i, x in enumerate(self.iou_thresholds):
            ends = ap_interval(tp[rank, i], group[rank], dim_zero_cat(self.n_gt), dim_zero_cat(self.gt_group))
            out.update({f"{self._key(x)}_{end}": v.float().to(self.device) for end, v in zip(("lo", "hi"), ends, strict=True)})
        return out

    @staticmethod
    def _key(threshold: float) -> str:
        return f"ap@{threshold:g}"


def split_metrics(metric: Optional[dict]) -> nn.ModuleDict:
    """The AP metric of the val and test splits under the root config's ``metric`` protocol
    (iou_thresholds, sort, distance_bins)."""
    metric = dict(metric or {})
    unknown = sorted(set(metric) - {"iou_thresholds", "sort", "distance_bins"})
    if unknown:
        raise ConfigError(f"metric has unknown key(s) {', '.join(unknown)}; it takes iou_thresholds, sort and distance_bins.")
    bins = metric.pop("distance_bins", None)  # test only: binning repeats the matching per bin
    return nn.ModuleDict({"val": BEVAveragePrecision(**metric), "test": BEVAveragePrecision(**metric, distance_bins=bins)})
