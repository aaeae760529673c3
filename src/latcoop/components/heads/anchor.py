# Over 300 lines: one head's decoder, anchor assignment, loss and decoding share the anchor layout
# (sizes, yaw bins, the flattening order), which a split would have to restate in each file.
"""``anchor``: U-Net decoder + anchor-based rotated-box detection head (coperception style)."""

from __future__ import annotations

import math
from typing import Literal

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from latcoop.core.errors import ConfigError, DataError
from latcoop.core.records import Detections
from latcoop.core.registry import register
from latcoop.core.resample import upsample_bilinear
from latcoop.geometry import boxes as box_ops
from latcoop.geometry.iou import rotated_iou
from latcoop.geometry.nms import batched_rotated_nms, used_columns

# Foreground prior of the classifier at initialisation (focal-loss practice: start near "background").
_PRIOR = 0.01


def _conv(in_channels: int, out_channels: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(in_channels, out_channels, 3, padding=1, bias=False),
        nn.BatchNorm2d(out_channels),
        nn.ReLU(inplace=True),
    )


def _dilated(channels: int, dilation: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(channels, channels, 3, padding=dilation, dilation=dilation, bias=False),
        nn.BatchNorm2d(channels),
        nn.ReLU(inplace=True),
    )


def softmax_focal_loss(logits: Tensor, target: Tensor, alpha: float, gamma: float) -> Tensor:
    """Per-anchor 2-way softmax focal loss: logits [..., 2], target [...] in {0, 1} -> [...]."""
    log_p = F.log_softmax(logits, -1)
    log_pt = log_p.gather(-1, target.long().unsqueeze(-1)).squeeze(-1)
    weight = torch.where(target.bool(), torch.full_like(log_pt, alpha), torch.full_like(log_pt, 1 - alpha))
    return -weight * (1 - log_pt.exp()).pow(gamma) * log_pt


@register("head", "anchor")
class AnchorHead(nn.Module):
    """Decode a fused collaboration-layer map into rotated car boxes.

    A U-Net decoder upsamples the fused map ``[B, channels, h, w]`` (stride ``stride``) by 2 per step,
    concatenating the ego's encoder skip of the same resolution and applying two 3x3 convs, until
    ``output_stride``. Every output cell carries ``len(anchors)`` anchors; per anchor the head
    predicts 2 class logits (background, vehicle) and 6 box codes (dx, dy, log dl, log dw, sin, cos;
    see ``latcoop.geometry.boxes.encode``).

    Args:
        channels: C of the fused map (``${encoder.channels}``).
        skip_channels: channels of the encoder skips, highest resolution first
            (``${encoder.widths}``); skip ``i`` of ``n`` has stride ``stride / 2**(n - i)``. The
            skips used are matched by spatial size at run time.
        stride: stride of the fused map in grid cells (``${encoder.stride}``).
        range_m: half extent of the grid in metres (``${data.grid.range}``).
        cell: grid cell size in metres (``${data.grid.cell}``).
        anchors: per-cell anchors ``[length, width, yaw]``.
        output_stride: stride (in grid cells) at which anchors sit; a power of 2 dividing ``stride``.
        pos_iou: anchors with rotated IoU >= this to a ground-truth box are positives.
        neg_iou: anchors whose best IoU is < this are negatives (in between: ignored). Each ground
            truth's best anchor is always positive.
        focal_alpha, focal_gamma: softmax focal loss parameters.
        loc_loss: ``"corner"`` (smooth-L1 between decoded and true BEV corners) or ``"smooth_l1"``
            (on the 6 box codes).
        cls_weight, loc_weight: weights of the two loss terms in ``"loss"``.
        score_threshold: minimum vehicle probability kept by ``decode``.
        nms_iou: rotated NMS threshold in ``decode``.
        max_detections: at most this many boxes per frame after NMS.
        pre_nms_top_k: only the top-scoring candidates per frame enter NMS (bounds its cost).
        context: residual 3x3 conv blocks on the fused map before the decoder, with dilations 1, 2,
            4, ... (0 = none). They widen the receptive field *after* fusion, so a car that only a
            neighbour sees is decoded from the fused map's surroundings, not from the ego's skips alone.
    """

    def __init__(
        self,
        channels: int,
        skip_channels: list[int],
        stride: int = 8,
        range_m: float = 32.0,
        cell: float = 1.0,
        anchors: list[list[float]] = ((4.5, 2.0, 0.0), (4.5, 2.0, math.pi / 2)),
        output_stride: int = 2,
        pos_iou: float = 0.6,
        neg_iou: float = 0.45,
        focal_alpha: float = 0.25,
        focal_gamma: float = 2.0,
        loc_loss: Literal["corner", "smooth_l1"] = "corner",
        cls_weight: float = 1.0,
        loc_weight: float = 1.0,
        score_threshold: float = 0.5,
        nms_iou: float = 0.1,
        max_detections: int = 64,
        pre_nms_top_k: int = 512,
        context: int = 0,
    ) -> None:
        super().__init__()
        skip_channels = [int(c) for c in skip_channels]
        anchor_list = [[float(v) for v in a] for a in anchors]
        steps = stride // output_stride if output_stride > 0 else 0
        if output_stride < 1 or stride % output_stride or steps & (steps - 1):
            raise ConfigError(
                f"head anchor: output_stride={output_stride} must be a power of 2 dividing stride={stride} "
                "(e.g. 1, 2, 4 or 8 for stride 8)."
            )
        if not anchor_list or any(len(a) != 3 or a[0] <= 0 or a[1] <= 0 for a in anchor_list):
            raise ConfigError(
                f"head anchor: anchors must be a non-empty list of [length, width, yaw] with positive sizes, got {anchors}."
            )
        if not 0 < neg_iou <= pos_iou <= 1:
            raise ConfigError(
                f"head anchor needs 0 < neg_iou <= pos_iou <= 1, got neg_iou={neg_iou}, pos_iou={pos_iou}."
            )
        if context < 0:
            raise ConfigError(f"head anchor: context must be >= 0 (blocks after fusion), got {context}.")
        if loc_loss not in ("corner", "smooth_l1"):
            raise ConfigError(f"head anchor: loc_loss must be 'corner' or 'smooth_l1', got {loc_loss!r}.")
        if range_m <= 0 or cell <= 0 or (2 * range_m / cell) % stride:
            raise ConfigError(
                f"head anchor: the grid (2 * range {range_m} / cell {cell} cells) must be a positive multiple of "
                f"stride {stride}."
            )
        self.channels, self.skip_channels, self.stride = channels, skip_channels, stride
        self.range_m, self.cell, self.output_stride = float(range_m), float(cell), output_stride
        self.pos_iou, self.neg_iou = pos_iou, neg_iou
        self.focal_alpha, self.focal_gamma, self.loc_loss = focal_alpha, focal_gamma, loc_loss
        self.cls_weight, self.loc_weight = cls_weight, loc_weight
        self.score_threshold, self.nms_iou = score_threshold, nms_iou
        self.max_detections, self.pre_nms_top_k = max_detections, pre_nms_top_k
        self.register_buffer("anchor_shapes", torch.tensor(anchor_list), persistent=False)
        self.num_anchors = len(anchor_list)

        self.context = nn.ModuleList([_dilated(channels, 2**i) for i in range(context)])
        # One decoder step per halving of the stride; step s uses skip n-1-s when it exists.
        self.skip_index: list[int] = []
        blocks, width = [], channels
        n_steps = steps.bit_length() - 1
        for s in range(n_steps):
            idx = len(skip_channels) - 1 - s
            skip = skip_channels[idx] if idx >= 0 else 0
            out = skip if skip > 0 else max(width // 2, 8)
            blocks.append(nn.Sequential(_conv(width + skip, out), _conv(out, out)))
            self.skip_index.append(idx)
            width = out
        self.decoder = nn.ModuleList(blocks)
        self.cls = nn.Conv2d(width, self.num_anchors * 2, 1)
        self.reg = nn.Conv2d(width, self.num_anchors * 6, 1)
        with torch.no_grad():
            bias = self.cls.bias.view(self.num_anchors, 2)
            bias[:, 0] = math.log((1 - _PRIOR) / _PRIOR)
            bias[:, 1] = 0.0
            self.reg.weight.mul_(0.1)
            self.reg.bias.zero_()
            self.reg.bias.view(self.num_anchors, 6)[:, 5] = 1.0  # cos dyaw = 1: start at the anchor heading

    # -- forward ----------------------------------------------------------------------------------
    def forward(self, fused: Tensor, skips: list[Tensor]) -> dict[str, Tensor]:
        """Raw outputs: ``"cls"`` [B, A*2, H', W'] logits and ``"reg"`` [B, A*6, H', W'] box codes."""
        if fused.dim() != 4 or fused.shape[1] != self.channels:
            raise DataError(
                f"head anchor expects the fused map [B, {self.channels}, h, w] (head.channels), got "
                f"{list(fused.shape)}. Make head.channels equal the fuser's output channels."
            )
        by_size = {tuple(s.shape[-2:]): s for s in skips}
        x = fused
        for block in self.context:
            x = x + block(x)
        for step, block in enumerate(self.decoder):
            x = upsample_bilinear(x, (2 * x.shape[-2], 2 * x.shape[-1]))
            want = self.skip_channels[self.skip_index[step]] if self.skip_index[step] >= 0 else 0
            if want:
                skip = by_size.get(tuple(x.shape[-2:]))
                if skip is None or skip.shape[1] != want or skip.shape[0] != x.shape[0]:
                    raise DataError(
                        f"head anchor decoder step {step} needs an encoder skip of shape "
                        f"[{x.shape[0]}, {want}, {x.shape[-2]}, {x.shape[-1]}], got skips "
                        f"{[list(s.shape) for s in skips]}. Make head.skip_channels equal encoder.widths."
                    )
                x = torch.cat([x, skip], 1)
            x = block(x)
        return {"cls": self.cls(x), "reg": self.reg(x)}

    # -- anchors ----------------------------------------------------------------------------------
    def anchor_grid(self, height: int, width: int, like: Tensor) -> Tensor:
        """Anchors [height * width * A, 5] in (row, column, anchor) order, centred on output cells."""
        expected = round(2 * self.range_m / (self.cell * self.output_stride))
        if height != expected or width != expected:
            raise DataError(
                f"head anchor: raw outputs are {height} x {width} cells but the grid (range {self.range_m} m, "
                f"cell {self.cell} m, output_stride {self.output_stride}) needs {expected} x {expected}. "
                "Make head.range_m/cell agree with data.grid."
            )
        step = 2 * self.range_m / width
        # Anchors in metres need more than half precision's ~3 significant digits.
        dtype = like.dtype if like.dtype in (torch.float32, torch.float64) else torch.float32
        ys = (torch.arange(height, device=like.device, dtype=dtype) + 0.5) * step - self.range_m
        xs = (torch.arange(width, device=like.device, dtype=dtype) + 0.5) * step - self.range_m
        yy, xx = torch.meshgrid(ys, xs, indexing="ij")
        a = self.num_anchors
        centres = torch.stack([xx, yy], -1)[:, :, None, :].expand(height, width, a, 2)
        shapes = self.anchor_shapes.to(xs)[None, None].expand(height, width, a, 3)
        return torch.cat([centres, shapes], -1).reshape(-1, 5)

    def _flatten(self, raw: dict[str, Tensor]) -> tuple[Tensor, Tensor, Tensor]:
        """logits [B, K, 2], codes [B, K, 6], anchors [K, 5] with K = H' * W' * A."""
        cls, reg = raw["cls"], raw["reg"]
        b, _, h, w = cls.shape
        a = self.num_anchors
        anchors = self.anchor_grid(h, w, reg)
        # Losses and decoding run in the anchors' precision (float32 under mixed precision).
        logits = cls.view(b, a, 2, h, w).permute(0, 3, 4, 1, 2).reshape(b, h * w * a, 2).to(anchors.dtype)
        codes = reg.view(b, a, 6, h, w).permute(0, 3, 4, 1, 2).reshape(b, h * w * a, 6).to(anchors.dtype)
        return logits, codes, anchors

    # -- training ---------------------------------------------------------------------------------
    @torch.no_grad()
    def assign(self, anchors: Tensor, gt_boxes: Tensor, gt_mask: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """Anchor labels by rotated IoU.

        Returns ``(positive [B, K], negative [B, K], matched_gt [B, K])``: every valid ground truth
        that overlaps any anchor makes its best anchor positive; otherwise IoU >= pos_iou is
        positive and best IoU < neg_iou negative.
        """
        b, m = gt_mask.shape
        k = anchors.shape[0]
        if m == 0:
            none = torch.zeros(b, k, dtype=torch.bool, device=anchors.device)
            return none, ~none, torch.zeros(b, k, dtype=torch.long, device=anchors.device)
        expanded, gt_boxes = anchors.unsqueeze(0).expand(b, k, 5), gt_boxes.to(anchors.dtype)
        # Only IoUs >= neg_iou change a label, so the others need no polygon clipping ...
        iou = rotated_iou(
            expanded, gt_boxes, pair_mask=gt_mask.unsqueeze(1), min_iou=self.neg_iou
        )  # [B, K, M]
        # ... except for ground truth that no anchor overlaps that much: it still needs its best anchor.
        lonely = gt_mask & (iou.amax(1) <= 0)
        if lonely.any():
            exact = rotated_iou(expanded, gt_boxes, pair_mask=lonely.unsqueeze(1))
            iou = torch.where(lonely.unsqueeze(1), exact, iou)
        iou = torch.where(gt_mask.unsqueeze(1), iou, torch.full_like(iou, -1.0))
        best_iou, matched = iou.max(-1)  # [B, K]
        positive = best_iou >= self.pos_iou
        negative = best_iou < self.neg_iou
        gt_best_iou, gt_best_anchor = iou.max(1)  # [B, M]
        forced = gt_mask & (gt_best_iou > 0)
        batch_idx = torch.arange(b, device=anchors.device).unsqueeze(1).expand(b, m)
        gt_idx = torch.arange(m, device=anchors.device).unsqueeze(0).expand(b, m)
        bi, ai, gi = batch_idx[forced], gt_best_anchor[forced], gt_idx[forced]
        positive[bi, ai] = True
        negative[bi, ai] = False
        matched[bi, ai] = gi
        return positive, negative, matched

    def loss(self, raw: dict[str, Tensor], gt_boxes: Tensor, gt_mask: Tensor) -> dict[str, Tensor]:
        """Detection losses: ``"loss"`` = cls_weight * cls + loc_weight * loc, plus ``"cls"`` and ``"loc"``."""
        logits, codes, anchors = self._flatten(raw)
        b = logits.shape[0]
        if gt_boxes.shape[0] != b or gt_boxes.shape[-1] != 5 or gt_mask.shape != gt_boxes.shape[:2]:
            raise DataError(
                f"head anchor loss needs gt_boxes [{b}, M, 5] and gt_mask [{b}, M], got "
                f"{list(gt_boxes.shape)} and {list(gt_mask.shape)}."
            )
        if gt_boxes.shape[1] == 0:  # one masked dummy box keeps the gathers below well-formed
            gt_boxes, gt_mask = gt_boxes.new_zeros(b, 1, 5), gt_mask.new_zeros(b, 1)
        positive, negative, matched = self.assign(anchors, gt_boxes, gt_mask.bool())
        num_pos = positive.sum().clamp(min=1).to(logits.dtype)
        focal = softmax_focal_loss(logits, positive, self.focal_alpha, self.focal_gamma)
        cls_loss = (focal * (positive | negative)).sum() / num_pos

        target_boxes = torch.gather(gt_boxes.to(codes.dtype), 1, matched.unsqueeze(-1).expand(b, -1, 5))[
            positive
        ]
        pos_anchors = anchors.unsqueeze(0).expand(b, -1, 5)[positive]
        pred = codes[positive]
        if pred.shape[0] == 0:
            loc_loss = codes.sum() * 0.0  # keeps the graph connected when a batch has no boxes
        elif self.loc_loss == "corner":
            pred_corners = box_ops.corners(box_ops.decode(pred, pos_anchors))
            true_corners = box_ops.corners(target_boxes)
            loc_loss = F.smooth_l1_loss(pred_corners, true_corners, reduction="sum") / (4 * num_pos)
        else:
            target = box_ops.encode(target_boxes, pos_anchors)
            loc_loss = F.smooth_l1_loss(pred, target, reduction="sum") / num_pos
        total = self.cls_weight * cls_loss + self.loc_weight * loc_loss
        return {"loss": total, "cls": cls_loss, "loc": loc_loss}

    # -- inference --------------------------------------------------------------------------------
    @torch.no_grad()
    def decode(self, raw: dict[str, Tensor]) -> Detections:
        """Scored boxes: vehicle probability >= score_threshold, rotated NMS, <= max_detections per frame.

        Returns ``Detections`` with D = the largest number kept in any frame of the batch
        (D <= max_detections), padded and masked.
        """
        logits, codes, anchors = self._flatten(raw)
        scores = F.softmax(logits, -1)[..., 1]  # [B, K]
        b, k = scores.shape
        top = min(self.pre_nms_top_k, k)
        top_scores, top_idx = scores.topk(top, dim=1)
        candidate = top_scores >= self.score_threshold
        # Candidates lead every row (topk sorts): ranks past the last one in any row are never used.
        top = used_columns(candidate)
        top_scores, top_idx, candidate = top_scores[:, :top], top_idx[:, :top], candidate[:, :top]
        top_codes = torch.gather(codes, 1, top_idx.unsqueeze(-1).expand(b, top, 6))
        top_boxes = box_ops.decode(top_codes, anchors[top_idx])
        keep = batched_rotated_nms(top_boxes, top_scores, candidate, self.nms_iou)
        d = min(self.max_detections, int(keep.sum(1).max()) if b and top else 0)
        key = torch.where(keep, top_scores, torch.full_like(top_scores, -1.0))
        # A stable sort, not topk: equal scores keep their rank order whatever the batch and d.
        best_scores, best = key.sort(dim=1, descending=True, stable=True)
        best_scores, best = best_scores[:, :d], best[:, :d]
        boxes = torch.gather(top_boxes, 1, best.unsqueeze(-1).expand(b, d, 5))
        mask = best_scores >= 0
        return Detections(
            boxes=boxes * mask.unsqueeze(-1),
            scores=torch.where(mask, best_scores, torch.zeros_like(best_scores)),
            mask=mask,
        )
