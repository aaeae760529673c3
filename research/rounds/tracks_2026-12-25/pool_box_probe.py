"""bev_flow's learnt displacement made rigid per car: each sender's detected boxes (its newest
frame, the frozen model's encoder and head alone, as box_flow's senders) pool the estimate over
their footprint (its mean, or its longest vector) and every cell of the box takes it; cells outside
the boxes keep the estimate ("outside=learnt") or stand still ("outside=zero"). N val batches, fixed tau.

    python research/rounds/tracks_2026-12-25/pool_box_probe.py <bev_flow checkpoint> <tau> [overrides]
"""

import sys

import torch

sys.path.insert(0, str(__import__("pathlib").Path(__file__).parents[1] / "motion_bound_2026-12-25"))
from probe_setup import frozen_model  # noqa: E402

from latcoop.geometry.raster import box_field  # noqa: E402

SCORE_MIN, MARGIN = 0.3, 1.0
model, batches, tau = frozen_model()
original = model.compensator.displacement
range_m = model.pipeline.range_m


def pooled(field, boxes, keep, how, outside):
    """field [E, 2, h, w]; boxes [E, D, 5] (ego frame now), keep [E, D]."""
    e, _, h, w = field.shape
    d = boxes.shape[1]
    owner, covered = box_field(boxes, (torch.arange(d, dtype=field.dtype) + 1).expand(e, d)[..., None], keep, (h, w), range_m, MARGIN)
    owner = owner[:, 0].long() - 1  # [E, h, w], -1 outside every box
    slot = torch.where(owner >= 0, owner + d * torch.arange(e)[:, None, None], e * d).flatten()  # e*d: a bin for none
    vectors = field.permute(0, 2, 3, 1).reshape(-1, 2)
    if how == "mean":
        total = torch.zeros(e * d + 1, 2).index_add_(0, slot, vectors)
        count = torch.zeros(e * d + 1).index_add_(0, slot, torch.ones(len(slot))).clamp_min(1)
        per_box = total / count[:, None]
    else:  # the longest vector on the box
        norm = vectors.norm(dim=1)
        best = torch.full((e * d + 1,), -1.0).scatter_reduce(0, slot, norm, "amax")
        is_best = norm >= best[slot] - 1e-9
        per_box = torch.zeros(e * d + 1, 2).index_put_((slot[is_best],), vectors[is_best])
    rigid = per_box[slot].view(e, h, w, 2).permute(0, 3, 1, 2)
    rest = field if outside == "learnt" else torch.zeros_like(field)
    return torch.where(covered, rigid, rest)


def ap(mode):
    metric = model.metrics["val"]; metric.reset()
    with torch.no_grad():
        for b in batches:
            m = b.neighbour_mask
            k = b.history_bev.shape[2]
            det = model.pipeline.sender_boxes(b.history_bev[m][:, -k:], b.history_pose[m].flatten(0, 1))
            boxes, keep = det.boxes[:, -1], det.mask[:, -1] & (det.scores[:, -1] >= SCORE_MIN)
            if mode != "learnt":
                how, outside = mode.split("/")
                model.compensator.displacement = lambda h, f, e, bx=boxes, kp=keep, hw=how, o=outside: pooled(original(h, f, e), bx, kp, hw, o)
            metric.update(model.detect(b, model(b)), b.gt_boxes, b.gt_mask)
            model.compensator.displacement = original
    return {k: round(float(v) * 100, 1) for k, v in metric.compute().items() if k in ("ap@0.5", "ap@0.7")}


for mode in ("learnt", "mean/learnt", "longest/learnt", "mean/zero", "longest/zero"):
    print(mode, ap(mode), flush=True)
