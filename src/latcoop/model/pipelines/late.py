"""``output`` stage (late fusion): every agent detects alone; the neighbours' boxes go to the ego
frame, optionally through a detection-level compensator (Kalman), and are merged by the fuser."""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor

from latcoop.core.records import CollabBatch, Detections
from latcoop.geometry.boxes import transform_boxes
from latcoop.latency.frames import FRAME_S
from latcoop.model.pipelines.base import Pipeline, link_tau, received_gaps

# A neighbour's box centred this close to the ego's sensor is the ego car itself (no other car can
# be there), which is never the ego's own ground truth.
EGO_RADIUS_M = 1.5


class LatePipeline(Pipeline):
    """Encoder -> head on the ego alone (training is single-agent); :meth:`detect` adds the
    neighbours' detections."""

    stage = "output"

    def forward(self, batch: CollabBatch, skip_head: bool) -> dict[str, Any]:
        encoded = self.encoder(batch.ego_bev)
        raw = self.head(encoded.feature, encoded.skips)
        # Neighbours' detections are only needed to evaluate; training is single-agent.
        return {"raw": raw}

    def detect(self, batch: CollabBatch, out: dict[str, Any]) -> Detections:
        """Every agent detects alone; neighbours' boxes go to the ego frame (via the compensator).

        Each distinct received grid of the batch is detected once (egos of one time step receive
        the same neighbour frames), in one encoder + head pass, and the ego's and the received
        frames are decoded (NMS) in one call.
        """
        # a component's module registers it when imported: left to the registry's first look-up
        from latcoop.components.fusers.late import distinct_frames

        raw = out["raw"]
        mask = batch.neighbour_mask
        b, j = mask.shape
        level = "bypassed" if self.bypass else self.compensator.level
        k = batch.history if level == "detection" else 1
        e = int(mask.sum())
        if e > 0:
            # [B*J*k, Z, H, W] (a view for k = 1 or the whole history); rows of the present links
            # in (link, frame) order; only the distinct ones are gathered and detected
            grids = batch.history_bev[:, :, -k:]
            grids = grids.reshape(b * j * k, *grids.shape[3:])
            received = mask[:, :, None].expand(b, j, k).reshape(-1).nonzero().squeeze(1)  # [E*k]
            distinct, inverse = distinct_frames(grids, received)
            encoded = self.encoder(grids[distinct])
            sent = self.head(encoded.feature, encoded.skips)
            both = self.head.decode({key: torch.cat([raw[key], sent[key]]) for key in raw})

            def rows(index: Tensor) -> Detections:  # those rows, trimmed to their largest count
                m = both.mask[index]
                n = int(m.sum(1).max()) if m.shape[0] else 0
                return Detections(boxes=both.boxes[index, :n], scores=both.scores[index, :n], mask=m[:, :n])

            ego, own = rows(torch.arange(b, device=mask.device)), rows(b + inverse)
        else:
            ego = self.head.decode(raw)
        d = ego.boxes.shape[1]
        boxes = ego.boxes.new_zeros(b, j, d, 5)
        scores = ego.scores.new_zeros(b, j, d)
        present = torch.zeros(b, j, d, dtype=torch.bool, device=ego.mask.device)
        if e > 0:
            poses = batch.history_pose[:, :, -k:][mask].flatten(0, 1)  # [E*k, 3]
            in_ego = transform_boxes(own.boxes, poses[:, None, :].expand(-1, own.boxes.shape[1], -1))
            dn = own.boxes.shape[1]
            in_ego = in_ego.view(e, k, dn, 5)
            s, m = own.scores.view(e, k, dn), own.mask.view(e, k, dn)
            if level == "detection":
                in_ego, s, m = self.compensator(in_ego, s, m, link_tau(batch, self.compensator), FRAME_S, received_gaps(batch, k))
            else:
                in_ego, s, m = in_ego[:, -1], s[:, -1], m[:, -1]
            d = max(d, in_ego.shape[1])
            boxes = pad_dim(boxes, 2, d).index_put((mask,), pad_dim(in_ego, 1, d))
            scores = pad_dim(scores, 2, d).index_put((mask,), pad_dim(s, 1, d))
            present = pad_dim(present, 2, d).index_put((mask,), pad_dim(m, 1, d))
        return self.fuser(ego, boxes, scores, in_ego_view(boxes, present, self.range_m))


def in_ego_view(boxes: Tensor, mask: Tensor, range_m: float) -> Tensor:
    """Keep neighbours' boxes that the ego's evaluation can count: centred inside the ego's grid
    square (the ground-truth range; detections beyond it are false positives by construction, the
    range mismatch that makes late fusion look worse in OpenCOOD) and not on the ego car itself."""
    centre = boxes[..., :2]
    inside = (centre.abs() < range_m).all(dim=-1)
    return mask & inside & (centre.norm(dim=-1) > EGO_RADIUS_M)


def pad_dim(x: Tensor, dim: int, size: int) -> Tensor:
    """Zero-pad ``x`` along ``dim`` up to ``size``."""
    missing = size - x.shape[dim]
    if missing <= 0:
        return x
    shape = list(x.shape)
    shape[dim] = missing
    return torch.cat([x, x.new_zeros(shape)], dim=dim)
