"""box_flow on the frozen DiscoNet (N val batches, fixed tau): with the senders' own detections,
and with their ground-truth boxes instead (perfect detections: what the tracker alone allows).
Overrides after the tau go to compose (e.g. compensator.min_speed=0).

    python research/rounds/motion_bound_2026-12-25/box_probe.py <DiscoNet checkpoint> <tau> [overrides]
"""

import torch
from probe_setup import frozen_model

from latcoop.core.records import Detections
from latcoop.geometry.boxes import transform_boxes

model, batches, tau = frozen_model(["method=disconet_box_flow", "data=default", "data.batch_size=8"])
pipeline = model.pipeline
detected = pipeline.sender_boxes


def ap(mode):
    metric = model.metrics["val"]; metric.reset()
    pipeline.bypass = mode == "none"
    with torch.no_grad():
        for b in batches:
            if mode == "truth":
                m = b.neighbour_mask
                k = b.history_gt_boxes.shape[2]
                poses = b.history_pose[:, :, -k:][m].flatten(0, 1)
                gt = b.history_gt_boxes[m]  # [E, k, M, 5] in each sender's frame
                boxes = transform_boxes(gt.flatten(0, 1), poses).view_as(gt)
                mask = b.history_gt_mask[m]
                pipeline.sender_boxes = lambda g, p, d=Detections(boxes=boxes, scores=mask.float(), mask=mask): d
            else:
                pipeline.sender_boxes = detected
            metric.update(model.detect(b, model(b)), b.gt_boxes, b.gt_mask)
    pipeline.sender_boxes = detected
    pipeline.bypass = False
    return {k: round(float(v) * 100, 1) for k, v in metric.compute().items() if k in ("ap@0.5", "ap@0.7")}


for mode in ("none", "detected", "truth"):
    print(mode, ap(mode), flush=True)
