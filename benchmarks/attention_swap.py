"""Is FASE's estimated attention what it costs? ``latcoop`` with the estimate's attention dropped.

FASE and SyncNet hand the fuser their estimated attention W~ instead of letting it compute the
attention of the estimated feature. This runs any ``latcoop`` command (``validate`` or ``test``)
with the recurrent compensators' attention output removed, so the fuser recomputes it from F~;
the same command without ``--swap`` is the unchanged run. Everything else (feature estimate, time
modulation, checkpoint) stays as trained.

    python benchmarks/attention_swap.py --swap validate ckpt_path=runs/r11/fase_seed43/checkpoints/last.ckpt \\
        channel=fixed channel.tau=5 logger=none hydra.run.dir=runs/diag/attention_swap/fase_seed43
    python benchmarks/attention_swap.py validate ckpt_path=... (the same, attention as estimated)
"""

from __future__ import annotations

import dataclasses
import sys

from latcoop.cli import main
from latcoop.components.compensators.recurrent import RecurrentCompensator


def drop_attention() -> None:
    """Make every recurrent compensator return no attention (the fuser then computes its own)."""
    forward = RecurrentCompensator.forward

    def without_attention(self, *args, **kwargs):
        return dataclasses.replace(forward(self, *args, **kwargs), attention=None)

    RecurrentCompensator.forward = without_attention


if __name__ == "__main__":
    argv = sys.argv[1:]
    if argv[:1] == ["--swap"]:
        drop_attention()
        argv = argv[1:]
    sys.exit(main(argv))
