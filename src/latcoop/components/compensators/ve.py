"""``ve``: vanilla estimation, one pyramid conv-LSTM branch over the received features only."""

from __future__ import annotations

from latcoop.components.compensators.recurrent import RecurrentCompensator
from latcoop.core.registry import register


@register("compensator", "ve")
class VanillaEstimation(RecurrentCompensator):
    """Paper's VE (Table 1 rows A-C): LSTM input ``e = F``, output ``F~(t0)``, no attention.

    The fuser recomputes the attention from ``F~``. ``time_modulation=true`` gives "VE + TM".
    Arguments as in :class:`RecurrentCompensator`.
    """

    component_name = "ve"
    symbiotic = False
