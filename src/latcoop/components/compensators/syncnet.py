"""``syncnet``: the paper's SyncNet, FASE + time modulation."""

from __future__ import annotations

from latcoop.components.compensators.fase import FeatureAttentionSymbioticEstimation
from latcoop.core.registry import register


@register("compensator", "syncnet")
class SyncNet(FeatureAttentionSymbioticEstimation):
    """FASE (dual-branch pyramid conv-LSTM) followed by time modulation of F~ and W~ (eq. 2a-2b).

    ``M_F = sigmoid(m_F(F~ | F(t0-tau) | T))``, ``F = F~ * M_F + F(t0-tau) * (1 - M_F)``, the same
    for W with m_W. Table 1 row F (``scales=1``: row D). Arguments as in
    :class:`RecurrentCompensator`; ``time_modulation`` defaults to true here.
    """

    component_name = "syncnet"
    default_time_modulation = True
