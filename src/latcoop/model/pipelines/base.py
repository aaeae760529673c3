"""The interface of a fusion stage's pipeline: how a batch flows through the four parts."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, Optional

import torch
from torch import Tensor

from latcoop.core.contracts import Parts
from latcoop.core.records import CollabBatch, Detections
from latcoop.latency.frames import FRAME_S
from latcoop.model.feature_cache import FeatureCache


class Pipeline(ABC):
    """One fusion stage (the fuser's ``stage``), chosen once when the detector is built.

    A plain object, not a module: it holds the detector's own parts, so the state dict keeps their
    names (``encoder.*``, ``compensator.*``, ``fuser.*``, ``head.*``).
    """

    stage: str

    def __init__(
        self, parts: Parts, range_m: float, feature_cache: Optional[FeatureCache], bypass: bool = False
    ) -> None:
        self.encoder, self.compensator, self.fuser, self.head = parts
        self.range_m, self.feature_cache = range_m, feature_cache
        # model.bypass_compensator: the newest received message goes to the fuser as it is, the
        # compensator's weights stay loaded and unused (what the compensator itself adds)
        self.bypass = bool(bypass)

    @abstractmethod
    def forward(self, batch: CollabBatch, skip_head: bool) -> dict[str, Any]:
        """The head's raw output under ``raw`` (None when ``skip_head`` and the stage can skip it:
        a training step without a detection loss), and whatever the losses read."""

    def detect(self, batch: CollabBatch, out: dict[str, Any]) -> Detections:
        """Decoded detections in the ego frame of the output of :meth:`forward`."""
        return self.head.decode(out["raw"])

    def targets(self, batch: CollabBatch, out: dict[str, Any]) -> dict[str, Optional[Tensor]]:
        """The supervision targets of the neighbours' features (the feature stage only)."""
        raise NotImplementedError(f"the '{self.stage}' fusion stage fuses no neighbour features, so it has no feature targets")


def _in_frames(seconds: Tensor) -> Tensor:
    """Seconds as frames of 0.2 s, float64; within 20 microseconds of a whole frame: that frame
    (so a synchronised world's ages are exactly today's whole frames)."""
    frames = seconds.double() / FRAME_S
    whole = frames.round()
    return torch.where((frames - whole).abs() < 1e-4, whole, frames)


def received_gaps(batch: CollabBatch, k: int) -> Tensor | None:
    """Frames (real-valued) between each of the k received frames of every present link and the
    one before ([E, k]; the first is 1), from their ages; None when the batch does not give them."""
    if batch.history_age is None:
        return None
    age = _in_frames(batch.history_age[:, :, -k:][batch.neighbour_mask])  # [E, k], oldest first
    return torch.cat([torch.ones_like(age[:, :1]), age[:, :-1] - age[:, 1:]], dim=1)


def link_tau(batch: CollabBatch, compensator) -> Tensor:
    """Each present link's latency [E] for ``compensator``: its newest received frame's real age in
    frames when the compensator declares ``real_age`` and the batch has ages (sensor phases and
    real-valued delays make them fractional), else the whole frames of ``batch.tau``."""
    mask = batch.neighbour_mask
    if getattr(compensator, "real_age", False) and batch.history_age is not None:
        return _in_frames(batch.history_age[..., -1][mask]).to(torch.float32)
    return batch.tau[mask]
