"""The data contracts that flow between latcoop's components.

Shapes use: B batch (egos), J neighbour slots per ego, E = number of present links (mask.sum()),
k history length, Z/H/W the BEV grid, C/h/w the collaboration-layer feature map, M boxes.
Poses are SE(2) ``(x, y, yaw)`` in metres/radians.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Optional

import torch
from torch import Tensor


@dataclass
class CollabBatch:
    """A collated batch of collaborative samples (one ego per sample).

    Attributes:
        ego_bev: [B, Z, H, W] the ego's occupancy grid at time t.
        history_bev: [B, J, k, Z, H, W] each neighbour's last k received grids, oldest first:
            q = k-1 .. 0 gives frames t - tau_j - q; each grid is in that neighbour's own frame at
            its capture time.
        history_pose: [B, J, k, 3] pose of the neighbour's sensor frame at each capture time,
            expressed in the ego's frame at time t (so warping with it lands in the ego's *now*).
        tau: [B, J] integer latency of each link in frames (0 for absent slots).
        neighbour_mask: [B, J] bool, True where the neighbour slot holds a real agent whose message
            arrived. Absent slots carry zeros and must be masked, never averaged in.
        current_bev: [B, J, Z, H, W] each neighbour's true grid at time t (supervision for
            compensators); zeros where unknown.
        current_pose: [B, J, 3] neighbour pose at t in the ego's frame at t.
        gt_boxes: [B, M, 5] ground-truth boxes (x, y, length, width, yaw) in the ego frame at t.
        gt_mask: [B, M] bool, True for real boxes (padding is False).
        history_gt_boxes: optional [B, J, k, M2, 5] each neighbour's own ground truth per history
            frame, in its own frame (for training a late-fusion/Kalman detector); may be None.
        history_gt_mask: optional [B, J, k, M2] bool.
        motion_mask: optional [B, J, H, W] bool, in the ego's grid at t: the cells a car covers at t
            or t - tau_j when it moved in between (``latcoop.data.motion``); None when the data
            cannot tell (random data, V2X-Sim).
        motion_flow: optional [B, J, 3, H, W] float, in the ego's grid at t: where each cell's content
            was at t - tau_j minus the cell (x, y, metres), and 1 where that is known (0 on cells a
            moved car vacated) (``latcoop.data.motion.motion_flow``); None as ``motion_mask``.
        forward_motion: optional [B, J, 3, H, W] float, in the ego's grid at t: where the content of
            each cell at t - tau_j is at t (x, y metres, the point's rigid motion with the car covering
            it), and 1 where a car covers the cell at t - tau_j (``latcoop.data.motion.forward_motion``,
            what annotated tracks give); None as ``motion_mask``.
        history_key: optional [B, J, k] int64, an id of each received grid (one per agent-frame of
            the split): equal keys are equal grids, so a frozen encoder's features can be cached.
        current_key: optional [B, J] int64, the id of each neighbour's grid at time t.
        history_age: optional [B, J, k] float32, seconds from each received grid's capture to the
            ego's present (its last entry is ``tau`` x 0.2 s on synchronised sensors with whole-frame
            delays; consecutive captures differ by 0.2 s, a stream's irregular ones by more, sensor
            phases and real delays make them any real number: docs/timing.md).
        meta: free-form per-sample info (scene id, t, ego index), not used by the model.
    """

    ego_bev: Tensor
    history_bev: Tensor
    history_pose: Tensor
    tau: Tensor
    neighbour_mask: Tensor
    current_bev: Tensor
    current_pose: Tensor
    gt_boxes: Tensor
    gt_mask: Tensor
    history_gt_boxes: Optional[Tensor] = None
    history_gt_mask: Optional[Tensor] = None
    motion_mask: Optional[Tensor] = None
    motion_flow: Optional[Tensor] = None
    forward_motion: Optional[Tensor] = None
    history_key: Optional[Tensor] = None
    current_key: Optional[Tensor] = None
    history_age: Optional[Tensor] = None
    meta: dict = field(default_factory=dict)

    @property
    def batch_size(self) -> int:
        return self.ego_bev.shape[0]

    @property
    def history(self) -> int:
        return self.history_bev.shape[2]

    def to(self, device: torch.device | str) -> CollabBatch:
        """Move every tensor to ``device`` (Lightning calls this through transfer_batch_to_device)."""
        moved = {}
        for f in fields(self):
            value = getattr(self, f.name)
            moved[f.name] = value.to(device) if isinstance(value, Tensor) else value
        return CollabBatch(**moved)


@dataclass
class EncoderOutput:
    """What an encoder returns.

    Attributes:
        feature: [N, C, h, w] the collaboration-layer feature (what is sent to other agents).
        skips: higher-resolution maps the head's decoder may use (the ego's own, never fused).
    """

    feature: Tensor
    skips: list[Tensor] = field(default_factory=list)


# attention_fn(ego [E, C, h, w], candidate [E, C, h, w]) -> unnormalised attention logits [E, 1, h, w]
AttentionFn = Callable[[Tensor, Tensor], Tensor]


@dataclass
class Compensated:
    """What a feature-level compensator returns for every present link.

    Attributes:
        feature: [E, C, h, w] estimated neighbour feature at the ego's current time, F~_j(t).
        attention: optional [E, 1, h, w] estimated attention logits W~_{j->i}(t); None means the
            fuser recomputes attention from ``feature``.
        losses: auxiliary losses the compensator adds itself (already weighted), by name.
        estimate: optional [E, C, h, w] the feature estimate before time modulation (supervised
            on its own so that the estimator keeps learning while the confidence is low).
        confidence: optional [E, 1, h, w] time modulation's confidence M in the estimate.
        flow: optional [E, 2, h, w] the backward flow the estimate was moved along (cells, x then
            y: the estimate at p reads the newest received map at p + flow), for flow supervision.
        displacement: optional [E, 2, h, w] where each cell of the newest received map moves by the
            ego's present (cells, x then y; a forward-moving compensator), for motion supervision.
        fuse_attention: whether the fuser weighs the neighbours by ``attention`` (false: it is only
            supervised, and the fuser computes the attention of ``feature``).
    """

    feature: Tensor
    attention: Optional[Tensor] = None
    losses: dict[str, Tensor] = field(default_factory=dict)
    estimate: Optional[Tensor] = None
    confidence: Optional[Tensor] = None
    flow: Optional[Tensor] = None
    displacement: Optional[Tensor] = None
    fuse_attention: bool = True


@dataclass
class Detections:
    """Decoded detections of one batch, padded.

    Attributes:
        boxes: [B, D, 5] (x, y, length, width, yaw) in the ego frame.
        scores: [B, D] confidence in [0, 1].
        mask: [B, D] bool, True for real detections.
    """

    boxes: Tensor
    scores: Tensor
    mask: Tensor
