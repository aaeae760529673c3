"""CollaborativeDetector: the LightningModule that wires encoder -> warp -> compensator -> fuser -> head.

It owns the losses (detection + the paper's fused-feature, feature and attention losses, Sec. 3.4)
and the BEV AP metrics; every other decision lives in a component. Three fusion stages are wired:
- ``feature`` (intermediate: DiscoNet, V2VNet, ...): neighbours' features are encoded, warped into
  the ego's current frame, brought to the present by the compensator, then fused;
- ``input`` (early fusion): neighbours' newest received grids are warped and merged before encoding;
- ``output`` (late fusion): every agent detects alone; boxes go to the ego frame, optionally through
  a detection-level compensator (Kalman), and are merged.
"""

from __future__ import annotations

import logging
from typing import Any, Optional, Union

import lightning as L
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from latcoop.data.world.traffic import FRAME_DT
from latcoop.errors import ConfigError, is_number
from latcoop.feature_cache import FeatureCache
from latcoop.flow_loss import flow_loss, target_flow
from latcoop.geometry.boxes import transform_boxes
from latcoop.geometry.warp import sample_flow, warp_to_ego
from latcoop.metrics import BEVAveragePrecision
from latcoop.skill import FeatureSkill, squared_errors
from latcoop.types import CollabBatch, Compensated, Detections

log = logging.getLogger("latcoop")



def check_channels(encoder: nn.Module, **parts: nn.Module) -> None:
    """Every part reading the collaboration layer must agree with the encoder's channel count."""
    expected = getattr(encoder, "channels", None)
    for name, part in parts.items():
        got = getattr(part, "channels", None)
        if expected is not None and got is not None and got != expected:
            raise ConfigError(
                f"{name} {type(part).__name__} expects {got} feature channels but encoder "
                f"{type(encoder).__name__} produces {expected}. Leave {name}.channels at "
                "${encoder.channels} or change encoder.channels."
            )


def check_pairing(compensator: nn.Module, fuser: nn.Module) -> None:
    """Fail at construction when a compensator cannot work with a fuser's fusion stage."""
    stage = getattr(fuser, "stage", "feature")
    level = getattr(compensator, "level", "feature")
    passthrough = getattr(compensator, "passthrough", False)
    comp_name, fuser_name = type(compensator).__name__, type(fuser).__name__
    if level == "detection" and stage != "output":
        raise ConfigError(
            f"Compensator {comp_name} works on detections, but fuser {fuser_name} fuses at the "
            f"'{stage}' stage. Use it with fuser=late (or choose a feature-level compensator)."
        )
    if level == "feature" and not passthrough and not getattr(fuser, "uses_neighbours", True):
        raise ConfigError(
            f"Fuser {fuser_name} ignores the neighbours, so compensator {comp_name} would train and never be "
            "used. Use compensator=none with it, or a collaborative fuser (disconet, v2vnet, attention, ...)."
        )
    if level == "feature" and stage in ("input", "output") and not passthrough:
        raise ConfigError(
            f"Compensator {comp_name} estimates features, but fuser {fuser_name} fuses at the "
            f"'{stage}' stage where there are no neighbour features. Use an intermediate fuser "
            "(disconet, v2vnet, attention, max, mean, sum, cat) or compensator=none"
            + (" / compensator=kalman." if stage == "output" else ".")
        )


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
        feature_cache_gib: float = 4.0,
        metric: Optional[dict] = None,
        oracle: Union[bool, str] = False,
        config: Optional[dict] = None,
    ) -> None:
        super().__init__()
        check_pairing(compensator, fuser)
        check_channels(encoder, compensator=compensator, fuser=fuser, head=head)
        self.encoder, self.compensator, self.fuser, self.head = encoder, compensator, fuser, head
        self.range_m = range_m
        self.stage = getattr(fuser, "stage", "feature")
        # The full run config travels inside every checkpoint, so `latcoop test ckpt_path=...`
        # rebuilds this model without the training overrides.
        self.save_hyperparameters({"config": config or {}})
        if not (is_number(init_lr_scale) and init_lr_scale > 0):
            raise ConfigError(f"model.init_lr_scale={init_lr_scale!r}: it must be a positive number (1 = the same lr as fresh parts).")
        self.optim_args = dict(
            lr=lr, weight_decay=weight_decay, milestones=list(lr_milestones or []), gamma=lr_gamma,
            init_lr_scale=float(init_lr_scale),
        )
        self.initialised: set[str] = set()  # parameter names loaded by init_from
        self.weights = dict(
            detection=detection_weight,
            fused=fused_weight,
            feature=feature_weight,
            attention=attention_weight,
            estimate=estimate_weight,
            flow=flow_weight,
        )
        if feature_loss not in FEATURE_LOSSES or not 0.0 <= static_weight <= 1.0:
            raise ConfigError(
                f"model.feature_loss={feature_loss!r} / static_weight={static_weight}: use feature_loss "
                f"{' or '.join(FEATURE_LOSSES)} and 0 <= static_weight <= 1."
            )
        self.feature_loss, self.static_weight = feature_loss, float(static_weight)
        # Evaluation only: the neighbours' features are replaced by the supervision target, what a
        # perfect compensator would send (the ceiling of compensation for that target).
        self.oracle = _oracle_mode(oracle)
        # A frozen (or evaluating) encoder's features of received grids, by agent-frame key.
        self.feature_cache = FeatureCache(feature_cache_gib) if feature_cache_gib > 0 else None
        metric = dict(metric or {})  # the AP protocol (root config `metric`): iou_thresholds, sort, distance_bins
        unknown = sorted(set(metric) - {"iou_thresholds", "sort", "distance_bins"})
        if unknown:
            raise ConfigError(f"metric has unknown key(s) {', '.join(unknown)}; it takes iou_thresholds, sort and distance_bins.")
        bins = metric.pop("distance_bins", None)  # test only: binning repeats the matching per bin
        self.metrics = nn.ModuleDict({
            "val": BEVAveragePrecision(**metric), "test": BEVAveragePrecision(**metric, distance_bins=bins),
        })
        self.skill = nn.ModuleDict({s: FeatureSkill() for s in ("val", "test")})
        if init_from:
            self._load_init(init_from)
        # Knowledge distillation (DiscoNet): an early-fusion checkpoint, loaded at the first
        # training step (evaluation never needs it) and kept out of this module's state dict.
        self.teacher_path, self.distill_weight = teacher, distill_weight
        self._teacher: list[CollaborativeDetector] = []
        self.frozen = list(freeze or [])
        for part in self.frozen:
            self._freeze(part)

    # -- model ------------------------------------------------------------------------------------
    def forward(self, batch: CollabBatch) -> dict[str, Any]:
        """Run the wired pipeline; returns the head's raw output (or late detections) and extras."""
        if self.stage == "input":
            return self._forward_early(batch)
        if self.stage == "output":
            return self._forward_late(batch)
        return self._forward_intermediate(batch)

    def _forward_intermediate(self, batch: CollabBatch) -> dict[str, Any]:
        mask = batch.neighbour_mask
        b, j = mask.shape
        # A pass-through compensator only reads the newest frame: encoding the k-1 older ones is waste.
        passthrough = getattr(self.compensator, "passthrough", False)
        k = 1 if passthrough else batch.history
        history = batch.history_bev[:, :, -k:][mask]  # [E, k, Z, H, W]: only present links are encoded
        e = history.shape[0]
        keys = batch.history_key[:, :, -k:][mask].flatten() if self._caching(batch) else None
        if keys is None:  # ego and all received frames go through the encoder in one call
            encoded = self.encoder(torch.cat([batch.ego_bev, history.flatten(0, 1)]))
            sent = encoded.feature[b:]
        else:  # the ego's skips feed the head; the received frames come from the cache
            encoded = self.encoder(batch.ego_bev)
            sent = self.feature_cache.features(self.encoder, history.flatten(0, 1), keys, _split(batch))
        ego = encoded.feature[:b]
        c, h, w = ego.shape[1:]
        neighbours = ego.new_zeros(b, j, c, h, w)
        attention = None
        out: dict[str, Any] = {}
        if e > 0:
            poses = batch.history_pose[:, :, -k:][mask].flatten(0, 1)
            received = warp_to_ego(sent, poses, self.range_m).view(e, k, c, h, w)
            link_ego = ego[mask.nonzero()[:, 0]]
            if passthrough:
                estimate = Compensated(feature=received[:, -1])
            else:
                attention_fn = self.fuser.attention if getattr(self.fuser, "has_attention", False) else None
                estimate = self.compensator(received, batch.tau[mask], link_ego, attention_fn)
            out.update(estimate=estimate, link_ego=link_ego, stale=received[:, -1], ego=ego)
            if self.oracle == "target":
                targets = self._targets(batch, out)
                estimate = Compensated(feature=targets["feature"], attention=None)
                if targets["attention"] is not None:
                    attention = targets["attention"]
            elif self.oracle == "flow":  # the stale map moved by the world's own motion, nothing else
                if batch.motion_flow is None:
                    raise ConfigError("model.oracle=flow needs data that knows each car's motion (the synthetic world).")
                flow, _ = target_flow(batch.motion_flow[mask], (h, w), self.range_m)
                estimate = Compensated(feature=sample_flow(received[:, -1], flow))
            neighbours = neighbours.index_put((mask,), estimate.feature)
            if estimate.attention is not None:
                attention = ego.new_zeros(b, j, 1, h, w).index_put((mask,), estimate.attention)
        fused = self.fuser(ego, neighbours, mask, attention)
        # a training step without a detection loss (stage 2 on feature losses only) skips the head
        skip_head = self.training and self.weights["detection"] == 0
        out.update(raw=None if skip_head else self.head(fused, [s[:b] for s in encoded.skips]), fused=fused, ego=ego)
        return out

    def _forward_early(self, batch: CollabBatch) -> dict[str, Any]:
        mask = batch.neighbour_mask
        b, j = mask.shape
        newest = batch.history_bev[:, :, -1][mask]  # stale grids: early fusion cannot compensate
        merged_neighbours = torch.zeros_like(batch.history_bev[:, :, -1])
        if newest.shape[0] > 0:
            warped = warp_to_ego(newest, batch.history_pose[:, :, -1][mask], self.range_m)
            merged_neighbours = merged_neighbours.index_put((mask,), warped)
        bev = self.fuser(batch.ego_bev, merged_neighbours, mask)
        encoded = self.encoder(bev)
        return {"raw": self.head(encoded.feature, encoded.skips)}

    def _forward_late(self, batch: CollabBatch) -> dict[str, Any]:
        encoded = self.encoder(batch.ego_bev)
        raw = self.head(encoded.feature, encoded.skips)
        # Neighbours' detections are only needed to evaluate; training is single-agent.
        return {"raw": raw}

    def _late_detections(self, batch: CollabBatch, raw: dict[str, Tensor]) -> Detections:
        """Every agent detects alone; neighbours' boxes go to the ego frame (via the compensator).

        Each distinct received grid of the batch is detected once (egos of one time step receive
        the same neighbour frames), in one encoder + head pass, and the ego's and the received
        frames are decoded (NMS) in one call.
        """
        from latcoop.components.fusers.late import distinct_frames

        mask = batch.neighbour_mask
        b, j = mask.shape
        level = getattr(self.compensator, "level", "feature")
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
                in_ego, s, m = self.compensator(in_ego, s, m, batch.tau[mask], FRAME_DT)
            else:
                in_ego, s, m = in_ego[:, -1], s[:, -1], m[:, -1]
            d = max(d, in_ego.shape[1])
            boxes = _pad_dim(boxes, 2, d).index_put((mask,), _pad_dim(in_ego, 1, d))
            scores = _pad_dim(scores, 2, d).index_put((mask,), _pad_dim(s, 1, d))
            present = _pad_dim(present, 2, d).index_put((mask,), _pad_dim(m, 1, d))
        return self.fuser(ego, boxes, scores, _in_ego_view(boxes, present, self.range_m))

    def _caching(self, batch: CollabBatch) -> bool:
        """Whether received grids are encoded through the feature cache: the batch names its grids
        and the encoder cannot change (frozen, or evaluating without gradients)."""
        if self.feature_cache is None or batch.history_key is None or batch.current_key is None:
            return False
        frozen = not any(p.requires_grad for p in self.encoder.parameters())
        return frozen or (not self.encoder.training and not torch.is_grad_enabled())

    def _forget_features(self) -> None:
        """A trainable encoder changes between epochs: its cached features must not outlive them."""
        if self.feature_cache is not None and any(p.requires_grad for p in self.encoder.parameters()):
            self.feature_cache.clear()

    # -- losses -----------------------------------------------------------------------------------
    def _losses(self, batch: CollabBatch, out: dict[str, Any]) -> dict[str, Tensor]:
        if out["raw"] is None:  # the head was skipped: no detection loss
            losses, total = {}, out["fused"].new_zeros(())
        else:
            det = self.head.loss(out["raw"], batch.gt_boxes, batch.gt_mask)
            losses = {f"det_{name}": value for name, value in det.items() if name != "loss"}
            total = self.weights["detection"] * det["loss"]
        estimate = out.get("estimate")
        if estimate is not None and any(p.requires_grad for p in self.compensator.parameters()):
            supervision = self._supervision_losses(batch, out)
            for name, value in supervision.items():
                losses[name] = value
                total = total + self.weights[name] * value
            for name, value in estimate.losses.items():
                losses[name] = value
                total = total + value
        if self.teacher_path and self.training and "fused" in out:
            losses["distill"] = self._distillation_loss(batch, out["fused"])
            total = total + self.distill_weight * losses["distill"]
        losses["loss"] = total
        return losses

    def _targets(self, batch: CollabBatch, out: dict[str, Any]) -> dict[str, Optional[Tensor]]:
        """What the neighbours would have sent with no latency (computed once per batch, no gradient):
        their true current features, attention and fused map, and the moving cells of each link."""
        if "targets" in out:
            return out["targets"]
        mask = batch.neighbour_mask
        estimate, ego = out["estimate"], out["ego"]
        with torch.no_grad():
            current = batch.current_bev[mask]
            if self._caching(batch):
                sent = self.feature_cache.features(self.encoder, current, batch.current_key[mask], _split(batch))
            else:
                sent = self.encoder(current).feature
            true = warp_to_ego(sent, batch.current_pose[mask], self.range_m)
            true_neighbours = torch.zeros_like(ego).unsqueeze(1).repeat(1, mask.shape[1], 1, 1, 1)
            true_neighbours = true_neighbours.index_put((mask,), true)
            true_attention = None
            if estimate.attention is not None:
                logits = self.fuser.attention(out["link_ego"], true)
                true_attention = logits.new_zeros(*mask.shape, *logits.shape[1:]).index_put((mask,), logits)
            true_fused = self.fuser(ego, true_neighbours, mask, true_attention)
            moving = None
            if batch.motion_mask is not None:  # grid cells -> feature cells: a cell moves if any of its cells does
                cells = batch.motion_mask[mask].unsqueeze(1).to(true.dtype)
                moving = F.adaptive_max_pool2d(cells, true.shape[-2:])
        out["targets"] = dict(feature=true, attention=true_attention, fused=true_fused, moving=moving)
        return out["targets"]

    def _feature_loss(self, value: Tensor, stale: Tensor, target: Tensor, moving: Optional[Tensor]) -> Tensor:
        """``mse``: plain MSE. ``motion``: squared error weighted 1 on moving cells and
        ``static_weight`` elsewhere, divided by the same sum for the stale message, so 1 means "as
        good as passing the stale message on", 0 perfect (its scale is 1 - skill)."""
        if self.feature_loss == "mse":
            return F.mse_loss(value, target)
        weight = torch.ones_like(value[:, :1]) if moving is None else self.static_weight + (1 - self.static_weight) * moving
        error = (weight * (value - target).square()).sum()
        baseline = (weight * (stale - target).square()).sum()
        return error / baseline.clamp_min(1e-12)

    def _supervision_losses(self, batch: CollabBatch, out: dict[str, Any]) -> dict[str, Tensor]:
        """Feature, attention and fused-feature losses against the neighbours' true current frames,
        and the feature loss of the estimate before time modulation (so the estimator keeps learning
        while the confidence M is low)."""
        estimate, stale = out["estimate"], out["stale"]
        targets = self._targets(batch, out)
        true, moving = targets["feature"], targets["moving"]
        losses = {
            "feature": self._feature_loss(estimate.feature, stale, true, moving),
            "fused": F.mse_loss(out["fused"], targets["fused"]),
        }
        if estimate.estimate is not None:
            losses["estimate"] = self._feature_loss(estimate.estimate, stale, true, moving)
        if estimate.attention is not None:
            losses["attention"] = F.mse_loss(estimate.attention, targets["attention"][batch.neighbour_mask])
        if self.weights["flow"] > 0 and estimate.flow is not None and batch.motion_flow is not None:
            motion = batch.motion_flow[batch.neighbour_mask]
            losses["flow"] = flow_loss(estimate.flow, motion, self.range_m, self.static_weight)
        return losses

    def _update_skill(self, batch: CollabBatch, out: dict[str, Any], stage: str) -> None:
        """Feature-space skill of the compensator (``latcoop.skill``), for learnable compensators."""
        estimate = out.get("estimate")
        if estimate is None or getattr(self.compensator, "passthrough", False):
            return
        targets = self._targets(batch, out)
        true, moving = targets["feature"], targets["moving"]
        confidence = estimate.confidence.flatten(1).mean(1) if estimate.confidence is not None else None
        self.skill[stage].update(
            batch.tau[batch.neighbour_mask],
            squared_errors(estimate.feature.detach(), true, moving),
            squared_errors(out["stale"], true, moving),
            confidence,
        )

    def _distillation_loss(self, batch: CollabBatch, fused: Tensor) -> Tensor:
        """MSE between the fused map and the early-fusion teacher's feature of the latency-free scene."""
        teacher = self._load_teacher()
        mask = batch.neighbour_mask
        with torch.no_grad():
            neighbours = torch.zeros_like(batch.current_bev)
            if mask.any():
                warped = warp_to_ego(batch.current_bev[mask], batch.current_pose[mask], self.range_m)
                neighbours = neighbours.index_put((mask,), warped)
            target = teacher.encoder(teacher.fuser(batch.ego_bev, neighbours, mask)).feature
        return F.mse_loss(fused, target)

    def _load_teacher(self) -> CollaborativeDetector:
        if not self._teacher:
            from latcoop.build import model_from_checkpoint

            teacher = model_from_checkpoint(self.teacher_path).to(self.device).eval().requires_grad_(False)
            if teacher.stage != "input" or getattr(teacher.encoder, "channels", None) != getattr(self.encoder, "channels", None):
                raise ConfigError(
                    f"model.teacher={self.teacher_path} must be an early-fusion detector (fuser=early) with "
                    f"encoder.channels={getattr(self.encoder, 'channels', '?')}; it has fuser stage "
                    f"'{teacher.stage}' and {getattr(teacher.encoder, 'channels', '?')} channels."
                )
            self._teacher.append(teacher)
        return self._teacher[0]

    # -- Lightning hooks --------------------------------------------------------------------------
    def training_step(self, batch: CollabBatch, batch_idx: int) -> Tensor:
        out = self(batch)
        losses = self._losses(batch, out)
        shown = {f"train/{k}": v.detach() for k, v in losses.items() if k != "loss"}
        confidence = getattr(out.get("estimate"), "confidence", None)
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
        self.metrics[stage].update(self.detect(batch, out), batch.gt_boxes, batch.gt_mask, frame_ids)
        self._update_skill(batch, out, stage)

    def validation_step(self, batch: CollabBatch, batch_idx: int) -> None:
        self._evaluate(batch, "val")

    def test_step(self, batch: CollabBatch, batch_idx: int) -> None:
        self._evaluate(batch, "test")

    def predict_step(self, batch: CollabBatch, batch_idx: int) -> Detections:
        return self.detect(batch)

    def detect(self, batch: CollabBatch, out: Optional[dict[str, Any]] = None) -> Detections:
        """Decoded detections in the ego frame for every sample of the batch."""
        out = out if out is not None else self(batch)
        if self.stage == "output":
            return self._late_detections(batch, out["raw"])
        return self.head.decode(out["raw"])

    def _log_metrics(self, stage: str) -> None:
        metric = self.metrics[stage]
        self.log_dict({f"{stage}/{k}": v for k, v in metric.compute().items()}, prog_bar=stage == "val")
        metric.reset()
        skill = self.skill[stage]
        if self.stage == "feature" and not getattr(self.compensator, "passthrough", False):
            # compute() is synchronised across DDP ranks, so every rank logs the same keys
            self.log_dict({f"{stage}/{k}": v for k, v in skill.compute().items() if not torch.isnan(v)})
        skill.reset()

    def on_train_epoch_start(self) -> None:
        self._forget_features()

    def on_validation_epoch_start(self) -> None:
        self._forget_features()

    def on_test_epoch_start(self) -> None:
        self._forget_features()

    def on_predict_epoch_start(self) -> None:
        self._forget_features()

    def on_validation_epoch_end(self) -> None:
        self._log_metrics("val")

    def on_test_epoch_end(self) -> None:
        self._log_metrics("test")

    def configure_optimizers(self) -> Any:
        named = [(n, p) for n, p in self.named_parameters() if p.requires_grad]
        if not named:
            raise ConfigError("Every parameter is frozen (model.freeze); nothing to train.")
        lr, scale = self.optim_args["lr"], self.optim_args["init_lr_scale"]
        # Parts loaded by init_from (a trained detector fine-tuned beside a fresh compensator) may
        # train slower than the fresh ones, so the compensator can learn fast without undoing them.
        groups = [
            {"params": [p for n, p in named if (n in self.initialised) == loaded], "lr": lr * (scale if loaded else 1.0)}
            for loaded in (False, True)
        ]
        groups = [g for g in groups if g["params"]]
        optimiser = torch.optim.Adam(groups, lr=lr, weight_decay=self.optim_args["weight_decay"])
        if not self.optim_args["milestones"]:
            return optimiser
        scheduler = torch.optim.lr_scheduler.MultiStepLR(optimiser, self.optim_args["milestones"], self.optim_args["gamma"])
        return {"optimizer": optimiser, "lr_scheduler": scheduler}

    # -- two-stage recipe -------------------------------------------------------------------------
    def _load_init(self, path: str) -> None:
        from latcoop.checkpoints import load_checkpoint

        state = load_checkpoint(path)["state_dict"]
        own = self.state_dict()
        usable = {k: v for k, v in state.items() if k in own and own[k].shape == v.shape}
        self.load_state_dict(usable, strict=False)
        self.initialised = set(usable)
        # the parts the checkpoint does not have (a new compensator) start fresh; a shape mismatch
        # in a part it does have means another architecture, which must not pass silently
        mismatched = sorted(k for k, v in state.items() if k in own and own[k].shape != v.shape)
        fresh = sorted({k.split(".", 1)[0] for k in own if k not in usable})
        message = f"model.init_from={path}: loaded {len(usable)} of {len(own)} tensors; fresh: {', '.join(fresh) or 'none'}"
        if mismatched:
            log.warning("%s; %d tensors of another shape were skipped (another architecture?), e.g. %s",
                        message, len(mismatched), ", ".join(mismatched[:3]))
        else:
            log.info(message)

    def train(self, mode: bool = True) -> CollaborativeDetector:
        # Frozen parts stay in eval mode (fixed batch-norm statistics) while the rest trains.
        super().train(mode)
        for part in getattr(self, "frozen", []):
            getattr(self, part).eval()
        return self

    def _freeze(self, part: str) -> None:
        parts = ("encoder", "compensator", "fuser", "head")
        if part not in parts:
            raise ConfigError(f"model.freeze names '{part}', which is not a part; use any of {', '.join(parts)}.")
        module = getattr(self, part)
        module.requires_grad_(False)
        module.eval()


FEATURE_LOSSES = ("mse", "motion")


def _split(batch: CollabBatch) -> str:
    """The split a batch was drawn from (keys are unique within a split only)."""
    split = batch.meta.get("split")
    return str(split[0]) if split else ""

# A neighbour's box centred this close to the ego's sensor is the ego car itself (no other car can
# be there), which is never the ego's own ground truth.
EGO_RADIUS_M = 1.5


def _in_ego_view(boxes: Tensor, mask: Tensor, range_m: float) -> Tensor:
    """Keep neighbours' boxes that the ego's evaluation can count: centred inside the ego's grid
    square (the ground-truth range; detections beyond it are false positives by construction, the
    range mismatch that makes late fusion look worse in OpenCOOD) and not on the ego car itself."""
    centre = boxes[..., :2]
    inside = (centre.abs() < range_m).all(dim=-1)
    return mask & inside & (centre.norm(dim=-1) > EGO_RADIUS_M)


def _pad_dim(x: Tensor, dim: int, size: int) -> Tensor:
    """Zero-pad ``x`` along ``dim`` up to ``size``."""
    missing = size - x.shape[dim]
    if missing <= 0:
        return x
    shape = list(x.shape)
    shape[dim] = missing
    return torch.cat([x, x.new_zeros(shape)], dim=dim)


def _oracle_mode(oracle: Union[bool, str, None]) -> Optional[str]:
    """``model.oracle``: false (none), true or ``target`` (the supervision target), ``flow`` (the
    stale map moved along the world's true motion)."""
    modes = {False: None, None: None, True: "target", "target": "target", "flow": "flow"}
    if oracle in modes:
        return modes[oracle]
    raise ConfigError(f"model.oracle={oracle!r}: use false, true (the supervision target) or flow (the world's true motion).")
