"""CollaborativeDetector: the LightningModule that wires encoder -> warp -> compensator -> fuser -> head.

It holds the four parts and the BEV AP metrics, and delegates the rest, chosen once when it is
built: the forward pass to the pipeline of the fuser's stage (``latcoop.model.pipelines``: feature,
input, output), the losses to ``latcoop.model.losses``, the optimiser to ``latcoop.model.optim``. Checkpoint
loading (``init_from``, the distillation teacher) is injected by ``latcoop.run.build``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Optional

import lightning as L
import torch
from torch import Tensor, nn

from latcoop.core.contracts import Parts
from latcoop.core.errors import ConfigError
from latcoop.core.records import CollabBatch, Detections
from latcoop.evaluation.estimate_metrics import EstimateMetrics
from latcoop.evaluation.metrics import split_metrics
from latcoop.latency.frames import FRAME_S
from latcoop.model.feature_cache import FeatureCache
from latcoop.model.losses import Distillation, Objective, TeacherLoader
from latcoop.model.optim import OptimiserSettings
from latcoop.model.pairing import check_parts
from latcoop.model.pipelines import make_pipeline
from latcoop.model.predictions import batch_records, link_maps

# model.init_from: (the detector, the checkpoint's path) -> the names of the tensors it loaded.
InitLoader = Callable[[nn.Module, str], set[str]]
PARTS = ("encoder", "compensator", "fuser", "head")


class CollaborativeDetector(L.LightningModule):
    """Collaborative BEV detector assembled from four registry components."""

    def __init__(
        self,
        encoder: nn.Module,
        compensator: nn.Module,
        fuser: nn.Module,
        head: nn.Module,
        range_m: float = 32.0,
        lr: float = 1e-3,
        weight_decay: float = 0.0,
        lr_milestones: Optional[list] = None,
        lr_gamma: float = 0.1,
        detection_weight: float = 1.0,
        fused_weight: float = 1.0,
        feature_weight: float = 0.1,
        attention_weight: float = 0.1,
        init_from: Optional[str] = None,
        init_lr_scale: float = 1.0,
        freeze: Optional[list] = None,
        teacher: Optional[str] = None,
        distill_weight: float = 1.0,
        feature_loss: str = "motion",
        static_weight: float = 0.5,
        estimate_weight: float = 1.0,
        flow_weight: float = 0.0,
        motion_weight: float = 0.0,
        motion_static_weight: float = 0.05,
        feature_cache_gib: float = 4.0,
        metric: Optional[dict] = None,
        bypass_compensator: bool = False,
        config: Optional[dict] = None,
        init_loader: Optional[InitLoader] = None,
        teacher_loader: Optional[TeacherLoader] = None,
    ) -> None:
        super().__init__()
        parts = Parts(encoder, compensator, fuser, head)
        check_parts(parts)
        self.encoder, self.compensator, self.fuser, self.head = parts
        self.range_m, self.stage = range_m, fuser.stage
        # The full run config travels inside every checkpoint, so `latcoop test ckpt_path=...`
        # rebuilds this model without the training overrides.
        self.save_hyperparameters({"config": config or {}})
        self.optimiser = OptimiserSettings(lr, weight_decay, lr_milestones, lr_gamma, init_lr_scale)
        self.initialised: set[str] = set()  # parameter names loaded by init_from
        weights = dict(detection=detection_weight, fused=fused_weight, feature=feature_weight,
                       attention=attention_weight, estimate=estimate_weight, flow=flow_weight, motion=motion_weight)
        # Knowledge distillation (DiscoNet): an early-fusion checkpoint, loaded at the first training step.
        distillation = Distillation(teacher, distill_weight, encoder.channels, range_m, teacher_loader) if teacher else None
        self.objective = Objective(head, compensator, weights, feature_loss, static_weight, range_m, distillation,
                                   motion_static_weight)
        # A frozen (or evaluating) encoder's features of received grids, by agent-frame key.
        self.feature_cache = FeatureCache(feature_cache_gib) if feature_cache_gib > 0 else None
        self.pipeline = make_pipeline(parts, range_m, self.feature_cache, bool(bypass_compensator))
        self.metrics = split_metrics(metric)
        self.estimate_metrics = EstimateMetrics(range_m, FRAME_S)
        if init_from:
            if init_loader is None:
                raise ConfigError(f"model.init_from={init_from} needs a checkpoint loader; build the detector with latcoop.run.build.build_model.")
            self.initialised = init_loader(self, init_from)
        self.frozen = list(freeze or [])
        for part in self.frozen:
            self._freeze(part)

    # -- model ------------------------------------------------------------------------------------
    def forward(self, batch: CollabBatch) -> dict[str, Any]:
        """Run the stage's pipeline; returns the head's raw output and what the losses read."""
        # a training step without a detection loss (stage 2 on feature losses only) skips the head
        return self.pipeline.forward(batch, skip_head=self.training and self.objective.weights["detection"] == 0)

    def detect(self, batch: CollabBatch, out: Optional[dict[str, Any]] = None) -> Detections:
        """Decoded detections in the ego frame for every sample of the batch."""
        return self.pipeline.detect(batch, out if out is not None else self(batch))

    def _losses(self, batch: CollabBatch, out: dict[str, Any]) -> dict[str, Tensor]:
        return self.objective(batch, out, self.pipeline.targets, self.training, self.device)

    def _targets(self, batch: CollabBatch, out: dict[str, Any]) -> dict[str, Optional[Tensor]]:
        return self.pipeline.targets(batch, out)

    # -- Lightning hooks --------------------------------------------------------------------------
    def training_step(self, batch: CollabBatch, batch_idx: int) -> Tensor:
        out = self(batch)
        losses = self._losses(batch, out)
        shown = {f"train/{k}": v.detach() for k, v in losses.items() if k != "loss"}
        estimate = out.get("estimate")
        confidence = estimate.confidence if estimate is not None else None
        if confidence is not None and confidence.numel():
            shown["train/confidence"] = confidence.detach().mean()
        self.log_dict(shown, batch_size=batch.batch_size)
        self.log("train/loss", losses["loss"].detach(), batch_size=batch.batch_size, prog_bar=True)
        return losses["loss"]

    def _evaluate(self, batch: CollabBatch, stage: str) -> None:
        out = self(batch)
        losses = self._losses(batch, out)
        self.log(f"{stage}/loss", losses["loss"], batch_size=batch.batch_size, sync_dist=True)
        # the dataset's sample indices key the frames, so frame-sorted AP does not depend on DDP sharding
        index = batch.meta.get("index")
        frame_ids = torch.as_tensor(index) if index is not None else None
        scenes = batch.meta.get("scene") if stage == "test" else None  # the bootstrap interval resamples scenes
        self.metrics[stage].update(self.detect(batch, out), batch.gt_boxes, batch.gt_mask, frame_ids, scenes)
        if out.get("estimate") is not None and self._estimates():
            self.estimate_metrics.update(stage, batch, out, self._targets)

    def validation_step(self, batch: CollabBatch, batch_idx: int) -> None:
        self._evaluate(batch, "val")

    def test_step(self, batch: CollabBatch, batch_idx: int) -> None:
        self._evaluate(batch, "test")

    def predict_step(self, batch: CollabBatch, batch_idx: int) -> list[dict]:
        out = self(batch)  # one record per ego frame (latcoop.reporting.pictures), with a compensator's feature maps
        estimated = out.get("estimate") is not None and self._estimates()
        return batch_records(batch, self.detect(batch, out), link_maps(out, self._targets(batch, out)) if estimated else None)

    def _log_metrics(self, stage: str) -> None:
        metric = self.metrics[stage]
        self.log_dict({f"{stage}/{k}": v for k, v in metric.compute().items()}, prog_bar=stage == "val")
        # the ego frames the AP is over, summed over DDP ranks: a run limited to a few batches says so
        self.log(f"{stage}/frames", metric.frames(), sync_dist=True, reduce_fx="sum")
        metric.reset()
        self.log_dict({f"{stage}/{k}": v for k, v in self.estimate_metrics.compute(stage).items()})

    def _estimates(self) -> bool:
        """Whether a compensator estimates the neighbours' features (not none, not bypassed)."""
        return self.stage == "feature" and not self.compensator.passthrough and not self.pipeline.bypass

    def _forget_features(self) -> None:
        """A trainable encoder changes between epochs: its cached features must not outlive them."""
        if self.feature_cache is not None and any(p.requires_grad for p in self.encoder.parameters()):
            self.feature_cache.clear()

    # every epoch starts by forgetting the features of a trainable encoder
    on_train_epoch_start = on_validation_epoch_start = on_test_epoch_start = on_predict_epoch_start = _forget_features

    def on_validation_epoch_end(self) -> None:
        self._log_metrics("val")

    def on_test_epoch_end(self) -> None:
        self._log_metrics("test")

    def configure_optimizers(self) -> Any:
        return self.optimiser.configure(self.named_parameters(), self.initialised)

    # -- two-stage recipe: frozen parts -----------------------------------------------------------
    def train(self, mode: bool = True) -> CollaborativeDetector:
        # Frozen parts stay in eval mode (fixed batch-norm statistics) while the rest trains.
        super().train(mode)
        for part in getattr(self, "frozen", []):
            getattr(self, part).eval()
        return self

    def _freeze(self, part: str) -> None:
        if part not in PARTS:
            raise ConfigError(f"model.freeze names '{part}', which is not a part; use any of {', '.join(PARTS)}.")
        module = getattr(self, part)
        module.requires_grad_(False)
        module.eval()
