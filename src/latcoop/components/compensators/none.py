"""``none``: the latency-unaware baseline, the newest received feature as if it were current."""

from __future__ import annotations

from typing import Optional

from torch import Tensor, nn

from latcoop.components.compensators.inputs import check_feature_inputs
from latcoop.core.records import AttentionFn, Compensated
from latcoop.core.registry import register


@register("compensator", "none")
class NoCompensation(nn.Module):
    """Return ``history[:, -1]`` unchanged (already warped to the ego's current frame).

    The attention is left to the fuser (None), which computes it from the stale feature, exactly
    like a collaborative detector that ignores latency. ``passthrough``: it changes nothing, so it
    also pairs with early and late fusers (which then use the newest received data as it is).

    Args:
        channels: C of the collaboration-layer feature (``${encoder.channels}``), checked only.
        history: k received frames per link (``${data.history}``), checked only.
    """

    level = "feature"
    real_age = True  # takes real-valued latencies (fractional frames: sensor phases, real delays)
    passthrough = True

    def __init__(self, channels: int, history: int) -> None:
        super().__init__()
        self.channels, self.history = channels, history

    def forward(
        self, history: Tensor, tau: Tensor, ego: Tensor, attention_fn: Optional[AttentionFn] = None
    ) -> Compensated:
        check_feature_inputs("none", history, tau, ego, self.channels, self.history, real=True)
        return Compensated(feature=history[:, -1])
