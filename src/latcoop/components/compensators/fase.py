"""``fase``: feature-attention symbiotic estimation (paper Algorithm 1), without time modulation."""

from __future__ import annotations

from latcoop.components.compensators.recurrent import RecurrentCompensator
from latcoop.core.registry import register


@register("compensator", "fase")
class FeatureAttentionSymbioticEstimation(RecurrentCompensator):
    """Two pyramid conv-LSTM branches p_F, p_W on the shared input ``e = F | W``.

    ``W = attention_fn(ego, F)`` for every received frame; the roll-out feeds back ``F~ | W~``;
    decoders d_F, d_W give ``F~(t0)`` and the attention logits ``W~(t0)``, which the fuser uses
    instead of recomputing attention. Beside a fuser without attention (``attention_fn`` None) the
    attention channel of ``e`` is zero, only the feature branch runs and the attention is None.
    Table 1 row E; ``time_modulation=true`` equals ``syncnet``. Arguments as in
    :class:`RecurrentCompensator`.
    """

    component_name = "fase"
    symbiotic = True
