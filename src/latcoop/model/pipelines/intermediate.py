"""``feature`` stage (intermediate fusion: DiscoNet, V2VNet, ...): neighbours' features are
encoded, warped into the ego's current frame, brought to the present by the compensator, fused."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Optional

import torch
import torch.nn.functional as F
from torch import Tensor

from latcoop.core.records import CollabBatch, Compensated, Detections
from latcoop.core.tensors import put_rows
from latcoop.geometry.boxes import transform_boxes
from latcoop.geometry.warp import vectors_to_ego, warp_to_ego
from latcoop.model.pipelines.base import Pipeline, link_tau, received_gaps


class IntermediatePipeline(Pipeline):
    """Encoder -> warp -> compensator -> fuser -> head; ``out`` also carries what the losses and the
    skill read: ``estimate`` (Compensated), ``link_ego``, ``stale``, ``ego``, ``fused``, and
    ``links`` ([E, 2]: the sample and slot of each link)."""

    stage = "feature"

    def forward(self, batch: CollabBatch, skip_head: bool) -> dict[str, Any]:
        mask = batch.neighbour_mask
        b, j = mask.shape
        # A pass-through compensator only reads the newest frame: encoding the k-1 older ones is waste.
        passthrough = self.compensator.passthrough or self.bypass
        k = 1 if passthrough else batch.history
        links = mask.nonzero()  # [E, 2]: the (sample, slot) of each present link; only those are encoded
        e = links.shape[0]
        keys = batch.history_key[:, :, -k:][mask].flatten() if self.caching(batch) else None
        if keys is None:  # ego and all received frames go through the encoder in one call
            history = batch.history_bev[:, :, -k:][mask]  # [E, k, Z, H, W]
            encoded = self.encoder(torch.cat([batch.ego_bev, history.flatten(0, 1)]))
            sent = encoded.feature[b:]
        else:  # the ego's skips feed the head; the received frames come from the cache
            encoded = self.encoder(batch.ego_bev)
            sent = self.feature_cache.features(self.encoder, _grids_of_rows(batch.history_bev, links, k), keys, split_of(batch))
        ego = encoded.feature[:b]
        c, h, w = ego.shape[1:]
        neighbours = ego.new_zeros(b, j, c, h, w)
        attention = None
        out: dict[str, Any] = {}
        if e > 0:
            poses = batch.history_pose[:, :, -k:][mask].flatten(0, 1)
            received = warp_to_ego(sent, poses, self.range_m).view(e, k, c, h, w)
            link_ego = ego[links[:, 0]]
            out.update(link_ego=link_ego, stale=received[:, -1], ego=ego, links=links)
            estimate, target_attention = self.compensate(batch, received, poses, link_ego, out)
            out["estimate"] = estimate
            if target_attention is not None:
                attention = target_attention
            neighbours = put_rows(neighbours, (mask,), estimate.feature)
            if estimate.attention is not None and estimate.fuse_attention:
                attention = put_rows(ego.new_zeros(b, j, 1, h, w), (mask,), estimate.attention)
        fused = self.fuser(ego, neighbours, mask, attention)
        out.update(raw=None if skip_head else self.head(fused, [s[:b] for s in encoded.skips]), fused=fused, ego=ego)
        return out

    def compensate(
        self, batch: CollabBatch, received: Tensor, poses: Tensor, link_ego: Tensor, out: dict[str, Any]
    ) -> tuple[Compensated, Optional[Tensor]]:
        """The neighbours' maps brought to the present: the compensator's estimate from the k
        received maps [E, k, C, h, w] (``poses`` [E*k, 3], their capture frames), and the fuser's
        attention when it must come from elsewhere (None here). The one step an evaluation-only
        pipeline replaces (the research area's oracles)."""
        if self.compensator.passthrough or self.bypass:
            return Compensated(feature=received[:, -1]), None
        mask = batch.neighbour_mask
        if getattr(self.compensator, "reads_grids", False):  # each sender's velocity from its own grids
            k = received.shape[1]
            grid_poses = poses.view(-1, k, 3)
            sent_velocity = self.compensator.sender(batch.history_bev[:, :, -k:][mask], grid_poses, self.range_m)
            velocity = vectors_to_ego(sent_velocity, grid_poses[:, -1], self.range_m)
            return self.compensator(received, link_tau(batch, self.compensator), link_ego, velocity=velocity), None
        if getattr(self.compensator, "reads_boxes", False):  # each sender's own detections of its frames
            boxes = self.sender_boxes(batch.history_bev[:, :, -received.shape[1]:][mask], poses)
            return self.compensator(received, link_tau(batch, self.compensator), link_ego, boxes=boxes, gaps=received_gaps(batch, received.shape[1])), None
        attention_fn = self.fuser.attention if self.fuser.has_attention else None
        return self.compensator(received, link_tau(batch, self.compensator), link_ego, attention_fn), None

    def sender_boxes(self, grids: Tensor, poses: Tensor) -> Detections:
        """What each sender detects alone in each of its k frames ``grids`` [E, k, Z, H, W] (this
        model's encoder and head with no neighbour, as the sender runs it), in the ego's frame now
        (``poses`` [E*k, 3]): boxes [E, k, D, 5], scores and mask [E, k, D]. The sender's own
        computation: no gradient, and batch norm in inference mode."""
        e, k = grids.shape[:2]
        modes = (self.encoder.training, self.head.training)
        self.encoder.eval(), self.head.eval()
        try:
            with torch.no_grad():
                encoded = self.encoder(grids.flatten(0, 1))
                alone = self.head.decode(self.head(encoded.feature, encoded.skips))
        finally:
            self.encoder.train(modes[0]), self.head.train(modes[1])
        d = alone.boxes.shape[1]
        boxes = transform_boxes(alone.boxes, poses).view(e, k, d, 5)
        return Detections(boxes=boxes, scores=alone.scores.view(e, k, d), mask=alone.mask.view(e, k, d))

    def targets(self, batch: CollabBatch, out: dict[str, Any]) -> dict[str, Optional[Tensor]]:
        """What the neighbours would have sent with no latency (computed once per batch, no gradient):
        their true current features, attention and fused map, and the moving cells of each link."""
        if "targets" in out:
            return out["targets"]
        mask = batch.neighbour_mask
        estimate, ego = out["estimate"], out["ego"]
        with torch.no_grad():
            if self.caching(batch):
                current = _grids_of_rows(batch.current_bev, out["links"])
                sent = self.feature_cache.features(self.encoder, current, batch.current_key[mask], split_of(batch))
            else:
                sent = self.encoder(batch.current_bev[mask]).feature
            true = warp_to_ego(sent, batch.current_pose[mask], self.range_m)
            true_neighbours = torch.zeros_like(ego).unsqueeze(1).repeat(1, mask.shape[1], 1, 1, 1)
            true_neighbours = put_rows(true_neighbours, (mask,), true)
            true_attention = None
            if estimate.attention is not None:
                logits = self.fuser.attention(out["link_ego"], true)
                true_attention = put_rows(logits.new_zeros(*mask.shape, *logits.shape[1:]), (mask,), logits)
            true_fused = self.fuser(ego, true_neighbours, mask, true_attention)
            moving = None
            if batch.motion_mask is not None:  # grid cells -> feature cells: a cell moves if any of its cells does
                cells = batch.motion_mask[mask].unsqueeze(1).to(true.dtype)
                moving = F.adaptive_max_pool2d(cells, true.shape[-2:])
        out["targets"] = dict(feature=true, attention=true_attention, fused=true_fused, moving=moving)
        return out["targets"]

    def caching(self, batch: CollabBatch) -> bool:
        """Whether received grids are encoded through the feature cache: the batch names its grids
        and the encoder cannot change (frozen, or evaluating without gradients)."""
        if self.feature_cache is None or batch.history_key is None or batch.current_key is None:
            return False
        frozen = not any(p.requires_grad for p in self.encoder.parameters())
        return frozen or (not self.encoder.training and not torch.is_grad_enabled())


def _grids_of_rows(grids: Tensor, links: Tensor, k: Optional[int] = None) -> Callable[[Tensor], Tensor]:
    """A function of row indices returning those rows' raw grids, gathered only when asked for (the
    feature cache asks only for the rows it lacks). ``grids`` [B, J, Z, H, W] with one row per link
    (``links`` [E, 2]: sample, slot), or [B, J, K, Z, H, W] with the k newest frames of each link
    (rows link-major, oldest first)."""

    def rows_of(rows: Tensor) -> Tensor:
        if k is None:
            return grids[links[rows, 0], links[rows, 1]]
        link = links[rows // k]
        return grids[link[:, 0], link[:, 1], grids.shape[2] - k + rows % k]

    return rows_of


def split_of(batch: CollabBatch) -> str:
    """The split a batch was drawn from (keys are unique within a split only)."""
    split = batch.meta.get("split")
    return str(split[0]) if split else ""

