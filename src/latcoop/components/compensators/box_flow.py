"""``box_flow``: the newest received map with every car the sender detected moved along its track.

Each sender runs its own detector on its own frames (the same model alone: encoder and head with no
neighbour) and sends its boxes beside its features (``message_size`` counts them). The receiver
tracks every link's boxes over its k received frames with a constant-velocity Kalman filter
(``kalman``), predicts each track by the link's tau, and gives each cell of a box's footprint (grown
by ``margin``) the box's displacement: one motion per car, where ``bev_flow``'s per-cell estimate
hedges between a car and the road around it. The newest map is then splatted forward along it
(``latcoop.geometry.splat``), the cells a car left cleared. It has no weights of its own: it runs on
a trained DiscoNet as it is (``latcoop test ckpt_path=<DiscoNet> method=disconet_box_flow``), and
end to end the fuser and head can learn its moved maps. CoBEVFlow's region-of-interest motion, from
the sender's detections.
"""

from __future__ import annotations

from typing import Optional

import torch
from torch import Tensor, nn

from latcoop.components.compensators.inputs import check_feature_inputs
from latcoop.components.compensators.kalman import KalmanCompensator
from latcoop.core.errors import ConfigError, DataError
from latcoop.core.records import AttentionFn, Compensated, Detections
from latcoop.core.registry import register
from latcoop.geometry.raster import box_field
from latcoop.geometry.splat import forward_splat


@register("compensator", "box_flow")
class BoxFlow(nn.Module):
    """The senders' detected cars moved, in their received maps, to where their tracks say they are now.

    Args:
        channels: C of the collaboration-layer feature (``${encoder.channels}``).
        history: k received frames per link (``${data.history}``).
        range_m: half-width of the map in metres (``${data.grid.range}``).
        frame_s: seconds per frame (``${latency.frame_s}``).
        score_min: boxes scoring below this are not moved.
        margin: metres added around each box's footprint (a car spans 2-3 cells of 2 m).
        moving_weight: the splatting weight of a cell moving a cell or more (a static one weighs 1).
        process_noise, measurement_noise, velocity_variance, gate, min_speed, heading: the tracker's
            (``kalman``'s arguments; ``max_coast`` is 0: only boxes of the newest frame are moved).
    """

    level = "feature"
    real_age = True  # takes real-valued latencies (fractional frames: sensor phases, real delays)
    passthrough = False
    reads_boxes = True  # the pipeline hands forward() each sender's detections of its k frames
    sends_boxes = True  # each message carries the sender's boxes beside its features (message_size counts them)

    def __init__(
        self,
        channels: int,
        history: int,
        range_m: float,
        frame_s: float = 0.2,
        score_min: float = 0.3,
        margin: float = 1.0,
        moving_weight: float = 20.0,
        process_noise: float = 4.0,
        measurement_noise: float = 0.25,
        velocity_variance: float = 100.0,
        gate: float = 4.0,
        min_speed: float = 1.0,
        heading: bool = True,
    ) -> None:
        super().__init__()
        if not range_m > 0 or not frame_s > 0:
            raise ConfigError(f"compensator 'box_flow': range_m={range_m} and frame_s={frame_s} must be positive.")
        if not 0 <= score_min < 1:
            raise ConfigError(f"compensator.score_min={score_min}: use a score in [0, 1).")
        if not margin >= 0:
            raise ConfigError(f"compensator.margin={margin}: use 0 or more metres.")
        if not moving_weight >= 1:
            raise ConfigError(f"compensator.moving_weight={moving_weight}: use 1 (no preference) or more.")
        self.channels, self.history, self.range_m, self.frame_s = channels, history, float(range_m), float(frame_s)
        self.score_min, self.margin, self.moving_weight = float(score_min), float(margin), float(moving_weight)
        self.tracker = KalmanCompensator(process_noise, measurement_noise, velocity_variance, gate, 0, min_speed, heading)

    def forward(
        self, history: Tensor, tau: Tensor, ego: Tensor, attention_fn: Optional[AttentionFn] = None,
        boxes: Optional[Detections] = None, gaps: Optional[Tensor] = None,
    ) -> Compensated:
        """history [E,k,C,h,w] (warped to the ego's now, oldest first), tau [E], ego [E,C,h,w];
        boxes: each sender's detections of its k frames in the ego's frame now ([E, k, D, 5], scores
        and mask [E, k, D]); gaps [E, k]: frames between the received frames (None: consecutive)."""
        check_feature_inputs("box_flow", history, tau, ego, self.channels, self.history, real=True)
        newest = history[:, -1]
        e, k = history.shape[:2]
        if boxes is None or boxes.boxes.dim() != 4 or tuple(boxes.boxes.shape[:2]) != (e, k):
            raise DataError(
                f"compensator 'box_flow' needs each sender's detections of its k = {k} frames, boxes [E, k, D, 5] "
                f"with E = {e} (the intermediate pipeline makes them), got "
                f"{None if boxes is None else tuple(boxes.boxes.shape)}."
            )
        if not e:
            return Compensated(feature=newest)
        keep = boxes.mask & (boxes.scores >= self.score_min)
        there, velocity, _, alive = self.tracker.track(boxes.boxes, boxes.scores, keep, self.frame_s, gaps)
        cells = (velocity * (tau.to(velocity.dtype) * self.frame_s).view(-1, 1, 1) / (2 * self.range_m / newest.shape[-1]))
        displacement, _ = box_field(there.to(newest.dtype), cells.to(newest.dtype), alive, tuple(newest.shape[-2:]), self.range_m, self.margin)
        size = displacement.norm(dim=1, keepdim=True).clamp(max=1.0)
        moved, _ = forward_splat(newest, displacement, 1.0 + (self.moving_weight - 1.0) * size)  # vacated cells: 0
        late = (tau > 0).view(-1, 1, 1, 1)
        return Compensated(feature=torch.where(late, moved, newest), displacement=displacement)
