"""Is FASE's estimated attention what it costs? ``latcoop`` with the estimate's attention dropped.

FASE and SyncNet hand the fuser their estimated attention W~ instead of letting it compute the
attention of the estimated feature. This runs any ``latcoop`` command (``validate`` or ``test``)
with the recurrent compensators' attention output removed, so the fuser recomputes it from F~;
the same command without ``--swap`` is the unchanged run. Everything else (feature estimate, time
modulation, checkpoint) stays as trained.

    python research/probes/attention_swap.py --swap validate ckpt_path=runs/r11/fase_seed43/checkpoints/last.ckpt \\
        channel=fixed channel.tau=5 logger=none hydra.run.dir=runs/diag/attention_swap/fase_seed43
    python research/probes/attention_swap.py validate ckpt_path=... (the same, attention as estimated)

``--unmodulated`` asks the same of SyncNet's time modulation: the fuser gets the feature estimate
from before the blend with the stale map (as if the confidence M were 1 everywhere).

    python research/probes/attention_swap.py --unmodulated validate ckpt_path=runs/r11/syncnet_seed43/checkpoints/last.ckpt ...
"""

from __future__ import annotations

import dataclasses
import sys

from latcoop.cli.main import main
from latcoop.components.compensators.recurrent import RecurrentCompensator


def drop_attention() -> None:
    """Make every recurrent compensator return no attention (the fuser then computes its own)."""
    forward = RecurrentCompensator.forward

    def without_attention(self, *args, **kwargs):
        return dataclasses.replace(forward(self, *args, **kwargs), attention=None)

    RecurrentCompensator.forward = without_attention


def drop_modulation() -> None:
    """Make every recurrent compensator with time modulation return its estimate before the blend."""
    forward = RecurrentCompensator.forward

    def unmodulated(self, *args, **kwargs):
        out = forward(self, *args, **kwargs)
        return out if out.estimate is None else dataclasses.replace(out, feature=out.estimate)

    RecurrentCompensator.forward = unmodulated


if __name__ == "__main__":
    argv = sys.argv[1:]
    while argv[:1] in (["--swap"], ["--unmodulated"]):
        (drop_attention if argv[0] == "--swap" else drop_modulation)()
        argv = argv[1:]
    sys.exit(main(argv))
