"""``linear``: extrapolate each neighbour's feature linearly from its last two received frames."""

from __future__ import annotations

from typing import Optional

import torch
from torch import Tensor, nn

from latcoop.core.records import AttentionFn, Compensated


class LinearExtrapolation(nn.Module):
    """F~(t) = F(t-tau) + gain * tau * (F(t-tau) - F(t-tau-1)), per link, with a learnable gain.

    A first-order motion model in feature space: cheap, needs k >= 2, and exact for tau = 0.

    Args:
        channels: C of the collaboration-layer feature (checked against the input).
        gain: initial value of the learnable extrapolation gain.
    """

    level = "feature"
    passthrough = False

    def __init__(self, channels: int, gain: float = 0.5) -> None:
        super().__init__()
        self.channels = channels
        self.gain = nn.Parameter(torch.tensor(float(gain)))

    def forward(self, history: Tensor, tau: Tensor, ego: Tensor, attention_fn: Optional[AttentionFn] = None) -> Compensated:
        if history.shape[1] < 2 or history.shape[2] != self.channels:
            raise ValueError(f"linear needs history [E, k>=2, {self.channels}, h, w], got {tuple(history.shape)}")
        newest, previous = history[:, -1], history[:, -2]
        steps = tau.to(history.dtype).view(-1, 1, 1, 1)
        return Compensated(feature=newest + self.gain * steps * (newest - previous))
