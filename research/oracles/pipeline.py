"""The oracle pipelines: what a perfect compensator would hand the fuser, for evaluation only.

``OraclePipeline`` is the product's intermediate pipeline with its compensation step replaced
(``IntermediatePipeline.compensate``); the modes:

- ``target``: the supervision target (the neighbours' true current features, ``data.supervision``);
- a number s in (0, 1): the stale map moved a fraction s of the way to the target,
  ``stale + s (target - stale)`` (how good an estimate must be, in feature space, for the detector
  to use it: its skill is 1 - (1 - s)^2);
- ``flow``: the stale map moved along the world's true motion; ``flow_erase``: the same with the
  cells a moved car vacated set to zero; ``flow_wide``: both a feature cell wider;
- ``grid_flow``: the newest received grid with its cars moved along that motion, then encoded.

The motion modes read ``batch.motion_flow``: evaluate with ``+data.motion_flow=true`` (the
synthetic world).
"""

from __future__ import annotations

from typing import Any, Union

from torch import Tensor

from latcoop.core.errors import ConfigError, is_number
from latcoop.core.records import CollabBatch, Compensated
from latcoop.geometry.warp import warp_to_ego
from latcoop.model.pipelines.intermediate import IntermediatePipeline
from oracles.motion import flow_in_sender_frame, grid_moved_by_true_motion, moved_by_true_motion

MOTION_ORACLES = ("flow", "flow_erase", "flow_wide", "grid_flow")


def oracle_mode(oracle: Union[bool, str, float, None]) -> Union[str, float]:
    """The mode of ``oracle``: ``target`` (or true), one of MOTION_ORACLES, or a number in (0, 1)."""
    modes = {True: "target", "target": "target", **{m: m for m in MOTION_ORACLES}}
    if isinstance(oracle, (bool, str)) and oracle in modes:
        return modes[oracle]
    if not isinstance(oracle, bool) and is_number(oracle) and 0 < oracle < 1:
        return float(oracle)
    raise ConfigError(
        f"oracle mode {oracle!r}: use target (the supervision target), flow (the world's true motion), "
        "flow_erase (the same, vacated cells emptied), flow_wide (both a cell wider), "
        "grid_flow (the received grid's cars moved before encoding) "
        "or a number between 0 and 1 (that fraction of the way from the stale map to the target)."
    )


class OraclePipeline(IntermediatePipeline):
    """The intermediate pipeline with the neighbours' maps replaced by an oracle's (see the module)."""

    def __init__(self, pipeline: IntermediatePipeline, mode: Union[str, float]) -> None:
        parts = (pipeline.encoder, pipeline.compensator, pipeline.fuser, pipeline.head)
        super().__init__(parts, pipeline.range_m, pipeline.feature_cache, pipeline.bypass)
        self.mode = mode

    def compensate(
        self, batch: CollabBatch, received: Tensor, poses: Tensor, link_ego: Tensor, out: dict[str, Any]
    ) -> tuple[Compensated, Any]:
        # the compensator still runs: targets() reads whether its estimate carries attention
        out["estimate"], _ = super().compensate(batch, received, poses, link_ego, out)
        stale = received[:, -1]
        if isinstance(self.mode, float):
            return Compensated(feature=stale + self.mode * (self.targets(batch, out)["feature"] - stale)), None
        if self.mode == "target":
            targets = self.targets(batch, out)
            return Compensated(feature=targets["feature"], attention=None), targets["attention"]
        if batch.motion_flow is None:
            raise ConfigError(f"oracle {self.mode} needs data that knows each car's motion: add +data.motion_flow=true (the synthetic world).")
        mask = batch.neighbour_mask
        if self.mode == "grid_flow":  # the newest received grid, its cars moved in the sender's frame, encoded
            newest = poses.view(*received.shape[:2], 3)[:, -1]
            flow = flow_in_sender_frame(batch.motion_flow[mask], newest, self.range_m)
            grid = grid_moved_by_true_motion(batch.history_bev[:, :, -1][mask], flow, self.range_m)
            return Compensated(feature=warp_to_ego(self.encoder(grid).feature, newest, self.range_m)), None
        return Compensated(feature=moved_by_true_motion(stale, batch.motion_flow[mask], self.range_m, self.mode)), None
