"""Where bev_flow's estimate loses AP (N val batches, fixed tau, frozen DiscoNet): the learnt
displacement with parts of it replaced by the truth.

    learnt          the estimate as it is
    cars_only       the estimate on the cells a moving car covers (truth's coverage >= 0.5), zero elsewhere
    true_on_cars    the truth on those cells, the estimate elsewhere
    true_length     the estimate's direction with the truth's length on those cells
    true            the truth everywhere

    python research/rounds/motion_bound_2026-12-25/decompose_probe.py <bev_flow checkpoint> <tau> [overrides]
"""

import torch
from probe_setup import frozen_model

from latcoop.geometry.warp import target_flow

model, batches, tau = frozen_model()
original = model.compensator.displacement


def mix(mode, learnt, truth, cover):
    cars = (cover >= 0.5) & (truth.norm(dim=1, keepdim=True) > 0.25)
    if mode == "cars_only":
        return torch.where(cars, learnt, torch.zeros_like(learnt))
    if mode == "true_on_cars":
        return torch.where(cars, truth, learnt)
    if mode == "true_length":
        scaled = learnt / learnt.norm(dim=1, keepdim=True).clamp_min(1e-6) * truth.norm(dim=1, keepdim=True)
        return torch.where(cars, scaled, learnt)
    return truth if mode == "true" else learnt


def ap(mode):
    metric = model.metrics["val"]; metric.reset()
    with torch.no_grad():
        for b in batches:
            truth, cover = target_flow(b.forward_motion[b.neighbour_mask], (32, 32), 32.0)
            model.compensator.displacement = lambda h, f, e, t=truth, c=cover: mix(mode, original(h, f, e), t, c)
            metric.update(model.detect(b, model(b)), b.gt_boxes, b.gt_mask)
    model.compensator.displacement = original
    return {k: round(float(v) * 100, 1) for k, v in metric.compute().items() if k in ("ap@0.5", "ap@0.7")}


for mode in ("learnt", "cars_only", "true_on_cars", "true_length", "true"):
    print(mode, ap(mode), flush=True)
