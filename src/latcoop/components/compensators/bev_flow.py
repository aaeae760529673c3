"""``bev_flow``: move the objects of the newest received map to where they are now.

The estimator reads the k received maps (warped to the ego's present), their frame differences,
the latency map T = tau / max_tau and (``ego``) the ego's current map, and outputs each cell's
velocity v (feature cells per frame, tanh-bounded by ``max_flow``) *where the content is* in the
newest received map. That map is then splatted forward along ``tau * v``
(``latcoop.geometry.splat``): a car's cells land where the car is now, a moving cell outweighs
the static one it lands on (``moving_weight``) and the cells a car left, which nothing lands on,
are cleared to a learnt "empty" feature (zero at the start). CoBEVFlow's BEV flow, dense and
forward rather than per region of interest.

``source`` says who estimates the velocity: ``feature``, the receiver, from the k received maps
(nothing more is sent); ``grid``, each sender, from its own last k LiDAR grids at full resolution
(``grid_velocity``), sent beside its features as two more channels (``message_size`` counts them)
and moved into the ego's present with them.

The velocity is supervised by the tracks' future (``model.motion_weight``,
``latcoop.data.motion.forward_motion``): what a real dataset's annotated tracks give, no
re-rendered scene needed. Its output layer starts at zero, so an untrained ``bev_flow`` returns the
stale map exactly (it equals ``none``).
"""

from __future__ import annotations

from typing import Optional

import torch
from torch import Tensor, nn

from latcoop.components.compensators.grid_velocity import GridVelocity
from latcoop.components.compensators.inputs import check_estimator_sizes, check_feature_inputs
from latcoop.components.compensators.unet import UNet
from latcoop.core.errors import ConfigError, DataError
from latcoop.core.records import AttentionFn, Compensated
from latcoop.core.registry import register
from latcoop.geometry.splat import forward_splat
from latcoop.latency.frames import MAX_TAU

SOURCES = ("feature", "grid")


@register("compensator", "bev_flow")
class BEVFlow(nn.Module):
    """The newest received map with every object moved along its estimated motion.

    Args:
        channels: C of the collaboration-layer feature (``${encoder.channels}``).
        history: k received frames per link (``${data.history}``).
        width: channels of the estimator's U-Net at full resolution.
        levels: its stride-2 levels below full resolution.
        max_tau: latency (frames) that maps to 1.0 in the latency map T.
        max_flow: the largest velocity, feature cells per frame (tanh bound).
        ego: the estimator also reads the ego's current map.
        moving_weight: the splatting weight of a cell moving a cell or more (a static one weighs
            1), so that a car outweighs the road it lands on.
        source: ``feature`` (the receiver estimates the velocity from the received maps) or
            ``grid`` (each sender from its own grids, sent with the message).
        z_cells: the grid's height cells (``${data.grid.z_cells}``; ``source=grid``).
        stride: the collaboration layer's stride (``${encoder.stride}``; ``source=grid``).
    """

    level = "feature"
    real_age = True  # takes real-valued latencies (fractional frames: sensor phases, real delays)
    passthrough = False

    def __init__(
        self,
        channels: int,
        history: int,
        width: int = 32,
        levels: int = 2,
        max_tau: int = MAX_TAU,
        max_flow: float = 2.0,
        ego: bool = True,
        moving_weight: float = 20.0,
        source: str = "feature",
        z_cells: int = 8,
        stride: int = 4,
    ) -> None:
        super().__init__()
        check_estimator_sizes(channels, history, width, levels, max_tau, max_flow)
        if not moving_weight >= 1:
            raise ConfigError(f"compensator.moving_weight={moving_weight}: use 1 (no preference) or more.")
        self.channels, self.history, self.max_tau, self.max_flow = channels, history, float(max_tau), float(max_flow)
        if source not in SOURCES:
            raise ConfigError(f"compensator.source={source!r}: use {' or '.join(SOURCES)} (who estimates the velocity).")
        if source == "grid" and (stride < 2 or stride & (stride - 1)):
            raise ConfigError(f"compensator.stride={stride}: the collaboration layer's stride must be a power of 2 of at least 2.")
        self.ego, self.moving_weight = bool(ego), float(moving_weight)
        self.reads_grids = source == "grid"  # the pipeline hands forward() each sender's velocity
        if self.reads_grids:
            self.sender = GridVelocity(int(z_cells), history, int(stride), width // 2, self.max_flow)
        else:
            inputs = channels * (2 * history - 1) + 1 + (channels if self.ego else 0)
            self.estimator = UNet(inputs, width, levels)
            self.velocity = nn.Conv2d(width, 2, 1)
            nn.init.zeros_(self.velocity.weight)  # no motion at the start: the estimate is the stale map
            nn.init.zeros_(self.velocity.bias)
        self.empty = nn.Parameter(torch.zeros(channels))  # what a vacated cell holds

    @staticmethod
    def sent_channels(args: dict) -> int:
        """Channels each message carries beside the features (``latcoop.latency.message_size``)."""
        return 2 if args.get("source") == "grid" else 0

    def forward(
        self, history: Tensor, tau: Tensor, ego: Tensor, attention_fn: Optional[AttentionFn] = None,
        velocity: Optional[Tensor] = None,
    ) -> Compensated:
        """history [E,k,C,h,w] (warped to the ego's now, oldest first), tau [E], ego [E,C,h,w];
        ``source=grid``: velocity [E,2,h,w], the senders' own (``sender``), in the ego's frame."""
        check_feature_inputs("bev_flow", history, tau, ego, self.channels, self.history, real=True)
        newest = history[:, -1]
        if not history.shape[0]:
            return Compensated(feature=newest)
        frames = tau.to(newest.dtype).view(-1, 1, 1, 1)
        if self.reads_grids:
            if velocity is None or velocity.shape != (newest.shape[0], 2, *newest.shape[-2:]):
                raise DataError(
                    "compensator 'bev_flow' with source=grid needs each sender's velocity [E, 2, h, w] "
                    f"(the pipeline computes it from the grids), got {None if velocity is None else tuple(velocity.shape)}."
                )
            displacement = velocity * frames
        else:
            displacement = self.displacement(history, frames, ego)
        size = displacement.norm(dim=1, keepdim=True).clamp(max=1.0)
        moved, coverage = forward_splat(newest, displacement, 1.0 + (self.moving_weight - 1.0) * size)
        moved = moved + (1.0 - coverage.clamp(max=1.0)) * self.empty.view(1, -1, 1, 1)
        late = (tau > 0).view(-1, 1, 1, 1)
        return Compensated(feature=torch.where(late, moved, newest), displacement=displacement)

    def displacement(self, history: Tensor, frames: Tensor, ego: Tensor) -> Tensor:
        """Where each cell of the newest received map goes in ``frames`` [E, 1, 1, 1] frames:
        [E, 2, h, w] feature cells, x then y (zero where tau is 0)."""
        newest = history[:, -1]
        parts = [
            history.flatten(1, 2),
            (history[:, 1:] - history[:, :-1]).flatten(1, 2),
            (frames / self.max_tau).expand(-1, 1, *newest.shape[-2:]),
        ]
        if self.ego:
            parts.append(ego)
        velocity = self.max_flow * torch.tanh(self.velocity(self.estimator(torch.cat(parts, dim=1))))
        return velocity * frames
