"""``direct``: one feed-forward pass per link instead of a recurrent roll-out.

A U-Net reads the k received maps, their frame differences, the latency map T = tau / max_tau and
(``ego``) the ego's current map, and outputs, for the whole latency at once:

- a velocity v (cells per frame, tanh-bounded by ``max_flow``): the estimate starts as the newest
  received map moved along the backward flow ``tau * v`` (a straight-line motion model);
- an erase gate (``erase``): the moved map times ``1 - clamp(g, 0, 1)``, so the cells a car left
  can be cleared instead of cancelled;
- a change added on top.

All three outputs start at zero, so an untrained ``direct`` returns the stale map exactly (it
equals ``none``). It costs one U-Net pass per link whatever tau (the LSTM compensators cost k + tau
- 1 steps), and its receptive field spans the map from the coarsest level (1/8 of the map at
``levels=3``), where the conv-LSTM sees 3x3 cells per step. Not a paper method: it is latcoop's
answer to the finding that the recurrent estimators' moving-cell skill stays below 0.5
(docs/results/findings.md).
"""

from __future__ import annotations

from typing import Optional

import torch
from torch import Tensor, nn

from latcoop.components.compensators.inputs import check_estimator_sizes, check_feature_inputs
from latcoop.components.compensators.unet import run_unet
from latcoop.core.records import AttentionFn, Compensated
from latcoop.core.registry import register
from latcoop.geometry.warp import sample_flow
from latcoop.latency.frames import MAX_TAU


def _block(in_channels: int, out_channels: int, stride: int = 1) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(in_channels, out_channels, 3, stride=stride, padding=1),
        nn.ReLU(inplace=True),
        nn.Conv2d(out_channels, out_channels, 3, padding=1),
        nn.ReLU(inplace=True),
    )


@register("compensator", "direct")
class DirectEstimation(nn.Module):
    """Tau-conditioned U-Net estimate of the neighbour's current feature, in one pass per link.

    Args:
        channels: C of the collaboration-layer feature (``${encoder.channels}``).
        history: k received frames per link (``${data.history}``).
        width: channels at full resolution; level l has ``width * (l + 2) / 2``.
        levels: stride-2 levels below full resolution.
        max_tau: latency (frames) that maps to 1.0 in the latency map T.
        max_flow: the largest velocity, cells per frame (tanh bound).
        ego: the U-Net also reads the ego's current map (where the ego sees the traffic now).
        erase: multiply the moved map by a learnt gate in [0, 1] (1 at the start).
    """

    level = "feature"
    real_age = True  # takes real-valued latencies (fractional frames: sensor phases, real delays)
    passthrough = False
    component_name = "direct"  # the registered name, for error messages
    symbiotic = False  # True (syncnet_direct): also reads the k received attention maps and estimates W

    def __init__(
        self,
        channels: int,
        history: int,
        width: int = 64,
        levels: int = 3,
        max_tau: int = MAX_TAU,
        max_flow: float = 2.0,
        ego: bool = True,
        erase: bool = True,
    ) -> None:
        super().__init__()
        check_estimator_sizes(channels, history, width, levels, max_tau, max_flow)
        self.channels, self.history, self.max_tau, self.max_flow = channels, history, float(max_tau), float(max_flow)
        self.ego, self.erase = bool(ego), bool(erase)
        inputs = channels * (2 * history - 1) + 1 + (channels if self.ego else 0) + (history if self.symbiotic else 0)
        widths = [width * (level + 2) // 2 for level in range(levels + 1)]
        self.inputs = _block(inputs, width)
        self.down = nn.ModuleList(_block(widths[i], widths[i + 1], stride=2) for i in range(levels))
        self.up = nn.ModuleList(
            nn.Sequential(nn.Conv2d(widths[i + 1] + widths[i], widths[i], 3, padding=1), nn.ReLU(inplace=True))
            for i in range(levels)
        )
        # change (C) | velocity (2) | erase gate (1) (| attention change (1)), zero at the start: the
        # estimate is the stale map
        self.out = nn.Conv2d(width, channels + 3 + (1 if self.symbiotic else 0), 1)
        nn.init.zeros_(self.out.weight)
        nn.init.zeros_(self.out.bias)

    def forward(
        self, history: Tensor, tau: Tensor, ego: Tensor, attention_fn: Optional[AttentionFn] = None
    ) -> Compensated:
        """history [E,k,C,h,w] (warped to the ego's now, oldest first), tau [E], ego [E,C,h,w]."""
        check_feature_inputs(self.component_name, history, tau, ego, self.channels, self.history, real=True)
        newest = history[:, -1]
        if not history.shape[0] or float(tau.max()) == 0:
            return Compensated(feature=newest)
        feature, _, flow = self._estimate(history, tau, ego)
        late = (tau > 0).view(-1, 1, 1, 1)
        return Compensated(feature=torch.where(late, feature, newest), flow=torch.where(late, flow, 0.0))

    def _estimate(
        self, history: Tensor, tau: Tensor, ego: Tensor, received_attention: Optional[Tensor] = None
    ) -> tuple[Tensor, Optional[Tensor], Tensor]:
        """The estimated feature (and, ``symbiotic``, attention from ``received_attention`` [E,k,1,h,w])
        and the backward flow ``tau * v`` of every link, tau = 0 included (callers keep the newest there)."""
        newest = history[:, -1]
        frames = tau.to(newest.dtype).view(-1, 1, 1, 1)
        parts = [
            history.flatten(1, 2),
            (history[:, 1:] - history[:, :-1]).flatten(1, 2),
            (frames / self.max_tau).expand(-1, 1, *newest.shape[-2:]),
        ]
        if self.ego:
            parts.append(ego)
        if self.symbiotic:
            parts.append(received_attention.flatten(1, 2))
        out = self.out(self._unet(torch.cat(parts, dim=1)))
        c = self.channels
        change, velocity, gate = out[:, :c], out[:, c : c + 2], out[:, c + 2 : c + 3]
        flow = self.max_flow * torch.tanh(velocity) * frames
        moved = sample_flow(newest, flow)
        if self.erase:
            moved = moved * (1.0 - gate.clamp(0.0, 1.0))
        attention = None
        if self.symbiotic:  # the attention moves with the traffic, plus its own change (not erased: W is a weight)
            attention = sample_flow(received_attention[:, -1], flow) + out[:, c + 3 :]
        return moved + change, attention, flow

    def _unet(self, x: Tensor) -> Tensor:
        return run_unet(self.inputs, self.down, self.up, x)
