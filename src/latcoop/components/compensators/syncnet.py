"""``syncnet``: the paper's SyncNet, FASE + time modulation."""

from __future__ import annotations

from latcoop.components.compensators.recurrent import RecurrentCompensator
from latcoop.core.registry import register
from latcoop.latency.frames import MAX_TAU


@register("compensator", "syncnet")
class SyncNet(RecurrentCompensator):
    """FASE (dual-branch pyramid conv-LSTM) followed by time modulation of F~ and W~ (eq. 2a-2b).

    ``M_F = sigmoid(m_F(F~ | F(t0-tau) | T))``, ``F = F~ * M_F + F(t0-tau) * (1 - M_F)``, the same
    for W with m_W. Table 1 row F (``scales=1``: row D). Arguments as in
    :class:`RecurrentCompensator`; ``time_modulation`` defaults to true here.
    """

    component_name = "syncnet"
    symbiotic = True

    def __init__(
        self,
        channels: int,
        history: int,
        hidden: int = 64,
        scales: int = 3,
        kernel_size: int = 3,
        time_modulation: bool = True,
        max_tau: int = MAX_TAU,
        modulation_hidden: int = 32,
        residual: bool = True,
        frame_differences: bool = True,
        confidence_bias: float = -2.0,
        input_width: int = 0,
        warp: bool = True,
        max_flow: float = 2.0,
        correlation: int = 0,
        warp_state: bool = False,
        erase: bool = False,
        shared_squeeze: bool = True,
        fuse_attention: bool = True,
        feature_reads_attention: bool = True,
        lstm_stride: int = 1,
    ) -> None:
        super().__init__(
            channels, history, hidden, scales, kernel_size, time_modulation, max_tau, modulation_hidden,
            residual, frame_differences, confidence_bias, input_width, warp, max_flow,
            correlation, warp_state, erase, shared_squeeze, fuse_attention,
            feature_reads_attention, lstm_stride,
        )
