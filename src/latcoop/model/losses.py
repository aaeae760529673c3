"""The detector's training objective: detection + the paper's fused-feature, feature and attention
losses (Sec. 3.4), the estimate's and the flow's supervision, and DiscoNet's distillation."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Optional

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from latcoop.core.errors import ConfigError
from latcoop.core.records import CollabBatch
from latcoop.geometry.warp import warp_to_ego
from latcoop.model.flow_loss import flow_loss, motion_loss

FEATURE_LOSSES = ("mse", "motion")
# The feature stage's supervision targets of a batch and its forward output (Pipeline.targets).
Targets = Callable[[CollabBatch, dict[str, Any]], dict[str, Optional[Tensor]]]
# model.teacher's path -> the detector it holds (injected by latcoop.run.build).
TeacherLoader = Callable[[str], nn.Module]


def motion_feature_loss(
    value: Tensor, stale: Tensor, target: Tensor, moving: Optional[Tensor], static_weight: float
) -> Tensor:
    """``model.feature_loss=motion``: squared error weighted 1 on moving cells and ``static_weight``
    elsewhere, divided by the same sum for the stale message (1 = as good as none, 0 = perfect)."""
    weight = torch.ones_like(value[:, :1]) if moving is None else static_weight + (1 - static_weight) * moving
    error = (weight * (value - target).square()).sum()
    baseline = (weight * (stale - target).square()).sum()
    return error / baseline.clamp_min(1e-12)


class Distillation:
    """MSE between the fused map and an early-fusion teacher's feature of the latency-free scene.

    The teacher is loaded at the first training step (evaluation never needs it) and, being held
    here rather than by a module, stays out of the student's state dict.
    """

    def __init__(self, path: str, weight: float, channels: int, range_m: float, loader: Optional[TeacherLoader]) -> None:
        self.path, self.weight, self.channels, self.range_m, self.loader = path, weight, channels, range_m, loader
        self.teacher: Optional[nn.Module] = None

    def __call__(self, batch: CollabBatch, fused: Tensor, device: torch.device) -> Tensor:
        teacher = self.load(device)
        mask = batch.neighbour_mask
        with torch.no_grad():
            neighbours = torch.zeros_like(batch.current_bev)
            if mask.any():
                warped = warp_to_ego(batch.current_bev[mask], batch.current_pose[mask], self.range_m)
                neighbours = neighbours.index_put((mask,), warped)
            target = teacher.encoder(teacher.fuser(batch.ego_bev, neighbours, mask)).feature
        return F.mse_loss(fused, target)

    def load(self, device: torch.device) -> nn.Module:
        if self.teacher is None:
            if self.loader is None:
                raise ConfigError(f"model.teacher={self.path} needs a checkpoint loader; build the detector with latcoop.run.build.build_model.")
            teacher = self.loader(self.path).to(device).eval().requires_grad_(False)
            if teacher.stage != "input" or teacher.encoder.channels != self.channels:
                raise ConfigError(
                    f"model.teacher={self.path} must be an early-fusion detector (fuser=early) with "
                    f"encoder.channels={self.channels}; it has fuser stage "
                    f"'{teacher.stage}' and {teacher.encoder.channels} channels."
                )
            self.teacher = teacher
        return self.teacher


class Objective:
    """The weighted sum of every loss of a batch, and each loss by name (what training logs).

    Args:
        weights: by loss name: detection, fused, feature, attention, estimate, flow, motion.
        feature_loss / static_weight: how a feature estimate is scored (:meth:`feature_loss`).
        distillation: the teacher's loss, or None.
    """

    def __init__(
        self, head: nn.Module, compensator: nn.Module, weights: dict[str, float], feature_loss: str,
        static_weight: float, range_m: float, distillation: Optional[Distillation], motion_static_weight: float = 0.05,
    ) -> None:
        if feature_loss not in FEATURE_LOSSES or not 0.0 <= static_weight <= 1.0:
            raise ConfigError(
                f"model.feature_loss={feature_loss!r} / static_weight={static_weight}: use feature_loss "
                f"{' or '.join(FEATURE_LOSSES)} and 0 <= static_weight <= 1."
            )
        self.head, self.compensator, self.weights = head, compensator, weights
        self.kind, self.static_weight, self.range_m = feature_loss, float(static_weight), range_m
        self.distillation = distillation
        self.motion_static_weight = float(motion_static_weight)

    def __call__(self, batch: CollabBatch, out: dict[str, Any], targets: Targets, training: bool, device: torch.device) -> dict[str, Tensor]:
        if out["raw"] is None:  # the head was skipped: no detection loss
            losses, total = {}, out["fused"].new_zeros(())
        else:
            det = self.head.loss(out["raw"], batch.gt_boxes, batch.gt_mask)
            losses = {f"det_{name}": value for name, value in det.items() if name != "loss"}
            total = self.weights["detection"] * det["loss"]
        estimate = out.get("estimate")
        if estimate is not None and any(p.requires_grad for p in self.compensator.parameters()):
            supervision = self.supervision(batch, out, targets)
            for name, value in supervision.items():
                losses[name] = value
                total = total + self.weights[name] * value
            for name, value in estimate.losses.items():
                losses[name] = value
                total = total + value
        if self.distillation is not None and training and "fused" in out:
            losses["distill"] = self.distillation(batch, out["fused"], device)
            total = total + self.distillation.weight * losses["distill"]
        losses["loss"] = total
        return losses

    def feature_loss(self, value: Tensor, stale: Tensor, target: Tensor, moving: Optional[Tensor]) -> Tensor:
        """``mse``: plain MSE. ``motion``: squared error weighted 1 on moving cells and
        ``static_weight`` elsewhere, divided by the same sum for the stale message, so 1 means "as
        good as passing the stale message on", 0 perfect (its scale is 1 - skill)."""
        if self.kind == "mse":
            return F.mse_loss(value, target)
        return motion_feature_loss(value, stale, target, moving, self.static_weight)

    def supervision(self, batch: CollabBatch, out: dict[str, Any], targets: Targets) -> dict[str, Tensor]:
        """Feature, attention and fused-feature losses against the neighbours' true current frames,
        the feature loss of the estimate before time modulation (so the estimator keeps learning
        while the confidence M is low), and the flow's and the displacement's against the world's
        motion. The targets pass (an encoder and fuser pass) runs only when a feature loss counts."""
        estimate = out["estimate"]
        losses: dict[str, Tensor] = {}
        if any(self.weights[name] > 0 for name in ("feature", "fused", "estimate", "attention")):
            losses.update(self.feature_supervision(batch, out, targets(batch, out)))
        if self.weights["flow"] > 0 and estimate.flow is not None and batch.motion_flow is not None:
            motion = batch.motion_flow[batch.neighbour_mask]
            losses["flow"] = flow_loss(estimate.flow, motion, self.range_m, self.static_weight)
        if self.weights["motion"] > 0 and estimate.displacement is not None and batch.forward_motion is not None:
            future, tau = batch.forward_motion[batch.neighbour_mask], batch.tau[batch.neighbour_mask]
            losses["motion"] = motion_loss(estimate.displacement, future, self.range_m, self.motion_static_weight, tau)
        return losses

    def feature_supervision(self, batch: CollabBatch, out: dict[str, Any], targets: dict[str, Optional[Tensor]]) -> dict[str, Tensor]:
        """The feature, fused-feature, estimate and attention losses (``supervision``'s first part)."""
        estimate, stale = out["estimate"], out["stale"]
        true, moving = targets["feature"], targets["moving"]
        losses = {
            "feature": self.feature_loss(estimate.feature, stale, true, moving),
            "fused": F.mse_loss(out["fused"], targets["fused"]),
        }
        if estimate.estimate is not None:
            losses["estimate"] = self.feature_loss(estimate.estimate, stale, true, moving)
        if estimate.attention is not None:
            losses["attention"] = F.mse_loss(estimate.attention, targets["attention"][batch.neighbour_mask])
        return losses
