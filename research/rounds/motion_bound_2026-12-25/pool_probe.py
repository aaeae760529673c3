"""A car's cells share one motion: bev_flow's learnt displacement replaced, on each cell that moves
at least ``thr`` cells, by the longest displacement within a ``size`` x ``size`` window (N val
batches, fixed tau, frozen DiscoNet). Beside it the learnt and the truth's length (decompose_probe).

    python research/rounds/motion_bound_2026-12-25/pool_probe.py <bev_flow checkpoint> <tau> [overrides]
"""

import torch
import torch.nn.functional as F
from probe_setup import frozen_model

model, batches, tau = frozen_model()
original = model.compensator.displacement


def pooled(d, size, thr):
    """On cells moving >= thr cells: the longest displacement of the window around them."""
    length = d.norm(dim=1, keepdim=True)
    _, where = F.max_pool2d(length, size, 1, size // 2, return_indices=True)
    flat = d.flatten(2)
    longest = torch.gather(flat, 2, where.flatten(2).expand(-1, 2, -1)).view_as(d)
    return torch.where(length >= thr, longest, d)


def ap(size, thr):
    metric = model.metrics["val"]; metric.reset()
    model.compensator.displacement = (lambda h, f, e: original(h, f, e)) if size == 1 else (lambda h, f, e: pooled(original(h, f, e), size, thr * f))
    with torch.no_grad():
        for b in batches:
            metric.update(model.detect(b, model(b)), b.gt_boxes, b.gt_mask)
    model.compensator.displacement = original
    return {k: round(float(v) * 100, 1) for k, v in metric.compute().items() if k in ("ap@0.5", "ap@0.7")}


for size, thr in [(1, 0), (3, 0.1), (3, 0.2), (3, 0.05), (5, 0.1)]:
    print(f"window {size} thr {thr} cells/frame", ap(size, thr), flush=True)
