"""``input`` stage (early fusion): the neighbours' newest received grids are warped and merged with
the ego's before encoding."""

from __future__ import annotations

from typing import Any

import torch

from latcoop.core.records import CollabBatch
from latcoop.geometry.warp import warp_to_ego
from latcoop.model.pipelines.base import Pipeline


class EarlyPipeline(Pipeline):
    """Warp -> fuser (merge grids) -> encoder -> head; the head always runs (``raw`` only)."""

    stage = "input"

    def forward(self, batch: CollabBatch, skip_head: bool) -> dict[str, Any]:
        mask = batch.neighbour_mask
        newest = batch.history_bev[:, :, -1][mask]  # stale grids: early fusion cannot compensate
        merged_neighbours = torch.zeros_like(batch.history_bev[:, :, -1])
        if newest.shape[0] > 0:
            warped = warp_to_ego(newest, batch.history_pose[:, :, -1][mask], self.range_m)
            merged_neighbours = merged_neighbours.index_put((mask,), warped)
        bev = self.fuser(batch.ego_bev, merged_neighbours, mask)
        encoded = self.encoder(bev)
        return {"raw": self.head(encoded.feature, encoded.skips)}
