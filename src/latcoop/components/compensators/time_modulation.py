"""Time modulation (paper Sec. 3.2, eq. 2a-2b, Fig. 5b).

``M = sigmoid(m(concat(estimate, latest, T)))`` is a per-cell confidence in the estimate
([E, 1, h, w], broadcast over channels); ``out = estimate * M + latest * (1 - M)``. ``T`` is the
latency map: each link's tau divided by ``max_tau``, expanded to [E, 1, h, w]. At low latency the
network can lean on the raw newest received map, at high latency on the estimate.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from latcoop.latency.frames import MAX_TAU


class TimeModulation(nn.Module):
    """Blend an estimate with the newest received map by a learnt, latency-conditioned confidence."""

    def __init__(self, channels: int, hidden: int = 32, max_tau: int = MAX_TAU, bias: float = 0.0) -> None:
        super().__init__()
        self.max_tau = float(max_tau)
        # A lightweight CNN (paper: "lightweight convolution neural network with a sigmoid").
        self.net = nn.Sequential(
            nn.Conv2d(2 * channels + 1, hidden, 3, padding=1),
            nn.ReLU(inplace=True),
            nn.Conv2d(hidden, 1, 3, padding=1),
        )
        # The initial confidence sigmoid(bias): below 0.5, the blend starts by trusting the stale map.
        nn.init.constant_(self.net[-1].bias, float(bias))

    def confidence_logits(self, estimate: Tensor, latest: Tensor, tau: Tensor) -> Tensor:
        """Logits of M [E, 1, h, w] (a separate method so tests can force the confidence)."""
        latency_map = (
            (tau.to(estimate.dtype) / self.max_tau).view(-1, 1, 1, 1).expand(-1, 1, *estimate.shape[-2:])
        )
        return self.net(torch.cat([estimate, latest, latency_map], dim=1))

    def forward(self, estimate: Tensor, latest: Tensor, tau: Tensor, with_confidence: bool = False):
        """``estimate``, ``latest`` [E, C, h, w], ``tau`` [E] -> the modulated map [E, C, h, w]
        (and the confidence M [E, 1, h, w] with ``with_confidence``)."""
        confidence = torch.sigmoid(self.confidence_logits(estimate, latest, tau))
        # latest + M (estimate - latest) = M estimate + (1 - M) latest, exact when nothing changed
        out = latest + confidence * (estimate - latest)
        return (out, confidence) if with_confidence else out
