"""``syncnet_direct``: SyncNet's symbiotic estimation and time modulation around ``direct``'s one pass.

The paper's SyncNet estimates the feature F and the attention W of a late message with a dual
pyramid conv-LSTM and blends both with the newest received ones by a learnt, latency-aware
confidence (time modulation). Here the two estimates come from one U-Net pass instead (the
estimator of ``direct``): it reads the k received maps, their differences, the latency map, the
ego's map and the k received attention maps W(t), and outputs the velocity, erase gate and change
of F and the change of W (W moves with the traffic). Time modulation is the paper's. Not a paper
method: it asks whether SyncNet's recurrent estimator is what holds it below ``direct``
(docs/results/findings.md).
"""

from __future__ import annotations

from typing import Optional

import torch
from torch import Tensor

from latcoop.components.compensators.direct import DirectEstimation
from latcoop.components.compensators.inputs import check_feature_inputs, frame_attention
from latcoop.components.compensators.time_modulation import TimeModulation
from latcoop.core.records import AttentionFn, Compensated
from latcoop.core.registry import register
from latcoop.latency.frames import MAX_TAU


@register("compensator", "syncnet_direct")
class SyncNetDirect(DirectEstimation):
    """One-pass estimate of F and W, each then time-modulated against the newest received one.

    Args: those of :class:`DirectEstimation`, and
        time_modulation: blend each estimate with the newest received map by a learnt confidence M.
        modulation_hidden: channels of the time-modulation CNNs m_F, m_W.
        confidence_bias: initial logit of M (-2: M = 0.12, trust the stale map at first).
    """

    component_name = "syncnet_direct"
    symbiotic = True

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
        time_modulation: bool = True,
        modulation_hidden: int = 16,
        confidence_bias: float = -2.0,
    ) -> None:
        super().__init__(channels, history, width, levels, max_tau, max_flow, ego, erase)
        self.modulate_feature = self.modulate_attention = None
        if time_modulation:
            self.modulate_feature = TimeModulation(channels, modulation_hidden, max_tau, confidence_bias)
            self.modulate_attention = TimeModulation(1, modulation_hidden, max_tau, confidence_bias)

    def forward(
        self, history: Tensor, tau: Tensor, ego: Tensor, attention_fn: Optional[AttentionFn] = None
    ) -> Compensated:
        """history [E,k,C,h,w] (warped to the ego's now, oldest first), tau [E], ego [E,C,h,w].

        Beside a fuser without attention (``attention_fn`` None) the W inputs are zero and no W is
        returned, as FASE's."""
        check_feature_inputs(self.component_name, history, tau, ego, self.channels, self.history, real=True)
        newest = history[:, -1]
        with_attention = attention_fn is not None
        if not history.shape[0] or float(tau.max()) == 0:
            return Compensated(feature=newest, attention=attention_fn(ego, newest) if with_attention else None)
        E, k, _, h, w = history.shape
        received = (
            frame_attention(attention_fn, ego, history) if with_attention else newest.new_zeros(E, k, 1, h, w)
        )
        estimate, attention, flow = self._estimate(history, tau, ego, received)
        feature, confidence = estimate, None
        if self.modulate_feature is not None:
            feature, confidence = self.modulate_feature(estimate, newest, tau, with_confidence=True)
            attention = self.modulate_attention(attention, received[:, -1], tau)
        late = (tau > 0).view(-1, 1, 1, 1)
        return Compensated(
            feature=torch.where(late, feature, newest),
            attention=torch.where(late, attention, received[:, -1]) if with_attention else None,
            estimate=torch.where(late, estimate, newest) if confidence is not None else None,
            confidence=confidence,
            flow=torch.where(late, flow, 0.0),
        )
