"""AP on N val batches at a fixed tau: bev_flow's learnt displacement scaled by s (the estimate is
shrunk: median |estimate| / |truth| about 0.6 on moving cars), beside none and the true motion.

    python research/rounds/motion_bound_2026-12-25/scale_probe.py <bev_flow checkpoint> <tau> [overrides]
"""

import os

import torch
from probe_setup import frozen_model

from latcoop.geometry.warp import target_flow

model, batches, tau = frozen_model()
SCALES = [float(s) for s in os.environ.get("SCALES", "1.0,1.3,1.6").split(",")]
original = model.compensator.displacement


def ap(mode, scale=1.0):
    metric = model.metrics["val"]; metric.reset()
    model.pipeline.bypass = mode == "none"
    with torch.no_grad():
        for b in batches:
            if mode == "true":
                tgt, _ = target_flow(b.forward_motion[b.neighbour_mask], (32, 32), 32.0)
                model.compensator.displacement = lambda h, f, e, tgt=tgt: tgt
            else:
                model.compensator.displacement = lambda h, f, e: scale * original(h, f, e)
            metric.update(model.detect(b, model(b)), b.gt_boxes, b.gt_mask)
    model.compensator.displacement = original
    return {k: round(float(v) * 100, 1) for k, v in metric.compute().items() if k in ("ap@0.5", "ap@0.7")}


print("none", ap("none"), flush=True)
for s in SCALES:
    print(f"learnt x{s}", ap("learnt", s), flush=True)
print("true", ap("true"), flush=True)
