"""How good a feature compensator's estimate is, at validation and test: its skill against the
neighbours' true current features (``latcoop.evaluation.skill``) and, for one that moves the objects
(``Compensated.displacement``), where it put them (``latcoop.evaluation.motion_error``)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Optional

import torch
from torch import Tensor, nn

from latcoop.core.records import CollabBatch
from latcoop.evaluation.motion_error import MotionError
from latcoop.evaluation.skill import FeatureSkill, squared_errors

STAGES = ("val", "test")


class EstimateMetrics(nn.Module):
    """Skill and motion error per evaluation stage; ``update`` per batch, ``compute`` per epoch."""

    def __init__(self, range_m: float, frame_s: float) -> None:
        super().__init__()
        self.skill = nn.ModuleDict({s: FeatureSkill() for s in STAGES})
        self.motion = nn.ModuleDict({s: MotionError(range_m, frame_s) for s in STAGES})

    def update(self, stage: str, batch: CollabBatch, out: dict[str, Any],
               targets: Callable[[CollabBatch, dict[str, Any]], dict[str, Optional[Tensor]]]) -> None:
        """Score ``out["estimate"]`` against ``targets(batch, out)`` (the pipeline's, computed only here)."""
        estimate, mask = out["estimate"], batch.neighbour_mask
        target = targets(batch, out)
        true, moving = target["feature"], target["moving"]
        self.skill[stage].update(batch.tau[mask], squared_errors(estimate.feature.detach(), true, moving),
                                 squared_errors(out["stale"], true, moving), estimate.confidence, moving)
        if estimate.displacement is not None and batch.forward_motion is not None:
            self.motion[stage].update(estimate.displacement, batch.forward_motion[mask], batch.tau[mask])

    def compute(self, stage: str) -> dict[str, Tensor]:
        """Every metric of the stage (NaN skills left out) by name; the stage's states are reset.
        compute() is synchronised across DDP ranks, so every rank logs the same keys."""
        skill, motion = self.skill[stage], self.motion[stage]
        out = {k: v for k, v in skill.compute().items() if not torch.isnan(v)} if skill.update_called else {}
        if motion.update_called:
            out.update(motion.compute())
        skill.reset()
        motion.reset()
        return out
