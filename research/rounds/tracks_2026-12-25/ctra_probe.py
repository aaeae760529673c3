"""The frozen DiscoNet with each received car moved by a motion model fed the senders' *true* boxes
(perfect tracks): constant velocity against constant turn rate and acceleration (the world's
``extrapolate_boxes``, k = 3), beside the true motion. N val batches, fixed tau.

    python research/rounds/tracks_2026-12-25/ctra_probe.py <bev_flow checkpoint> <tau> [overrides]
"""

import sys

import numpy as np
import torch

sys.path.insert(0, str(__import__("pathlib").Path(__file__).parents[1] / "motion_bound_2026-12-25"))
from probe_setup import frozen_model  # noqa: E402

from latcoop.data.motion import forward_motion  # noqa: E402
from latcoop.data.world.extrapolate import extrapolate_boxes  # noqa: E402
from latcoop.geometry.warp import target_flow  # noqa: E402

model, batches, tau = frozen_model()
from world import val_scenes  # noqa: E402

scenes, grid = val_scenes()
original = model.compensator.displacement


def modelled(b, k):
    """forward_motion [E, 3, H, W] with the cars of t replaced by their extrapolation from frames
    t-tau-k+1..t-tau (each link's own tau)."""
    out = torch.zeros_like(b.forward_motion)
    meta = b.meta
    for i in range(len(meta["t"])):  # a probe, not a forward pass
        scene, t, ego = scenes[int(meta["scene"][i])], int(meta["t"][i]), int(meta["ego"][i])
        boxes = scene["car_boxes"].astype(np.float64)
        pose = scene["agent_pose"][ego, t].astype(np.float64)
        for j, sender in enumerate(meta["neighbours"][i].tolist()):
            tj = int(b.tau[i, j])
            if not b.neighbour_mask[i, j] or tj == 0:
                continue
            predicted = extrapolate_boxes(boxes[t - tj - k + 1 : t - tj + 1], tj)
            seen = scene["counts"][[sender], t - tj] >= 1
            out[i, j] = torch.from_numpy(forward_motion(boxes[[t - tj]], predicted, pose, grid, seen=seen)[0])
    return out[b.neighbour_mask]


def ap(mode):
    metric = model.metrics["val"]; metric.reset()
    with torch.no_grad():
        for b in batches:
            if mode == "true":
                field = b.forward_motion[b.neighbour_mask]
            else:
                field = modelled(b, {"cv": 2, "ctra": 3}[mode])
            truth, cover = target_flow(field, (32, 32), 32.0)
            model.compensator.displacement = lambda h, f, e, t=truth: t
            metric.update(model.detect(b, model(b)), b.gt_boxes, b.gt_mask)
    model.compensator.displacement = original
    return {k: round(float(v) * 100, 1) for k, v in metric.compute().items() if k in ("ap@0.5", "ap@0.7")}


for mode in ("cv", "ctra", "true"):
    print(mode, ap(mode), flush=True)
