"""`make benchmark-timing`: sub-frame latency and sensor phases, on the benchmark's trained models.

The default world again with every agent's sensor at its own random phase (``data.timing.phase=random``:
fixed per scene, uniform in the 0.2 s frame period), every message delayed by exactly 0, 100, 200,
300 or 500 ms (``channel=fixed channel.continuous=true``), so the ages the ego sees are real:
a delay plus up to a frame of phase. Beside them the synchronised world at no delay (what sensor
phase alone costs). Window tests (``latcoop test``) of `make benchmark`'s single-agent and DiscoNet
runs and `make benchmark-objects`' ``bev_flow`` end to end (with its bypassed twin), and late
fusion with the Kalman predictor, which reads the real ages. The synchronised rows raise
``data.max_tau`` by 2 so that both worlds test the same ego frames (a phased world's first sample
is 2 frames later).

    python -m latcoop.bench.timing [--runs runs/benchmark] [--out docs/results/timing] [--print]
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Optional

from latcoop.bench.serial import serial_main
from latcoop.data.synthetic.dataset import PHASE_FRAMES
from latcoop.latency.frames import FRAME_S, MAX_TAU

DELAYS_MS = (0, 100, 200, 300, 500)
PHASES = ["data.timing.phase=random"]
SYNCHRONISED = [f"data.max_tau={MAX_TAU + PHASE_FRAMES}"]  # the same ego frames as the phased rows
# row -> (its training run, its method overrides, the delays it is tested at)
ROWS = {
    "single": ("single", [], (0,)),
    "disconet": ("disconet", [], DELAYS_MS),
    # two-stage: the frozen DiscoNet's fuser and head, so "disconet" is its bypassed twin
    "disconet_bev_flow": ("bev_flow", [], DELAYS_MS),
    "disconet_bev_flow_e2e": ("bev_flow_e2e", [], DELAYS_MS),
    "disconet_bev_flow_e2e_bypassed": ("bev_flow_e2e", ["model.bypass_compensator=true"], DELAYS_MS),
    "late": ("single", ["method=late"], (0, 200)),
    "late_kalman_heading": ("single", ["method=late_kalman_heading"], (0, 200)),
}


def delay(ms: int) -> list[str]:
    return ["channel=fixed", "channel.continuous=true", f"channel.tau={ms / 1000 / FRAME_S:g}"]


def steps(runs: Path) -> list[list[str]]:
    """The latcoop command lines, run folders under ``<runs>/timing``."""
    plan = []
    for row, (source, method, delays) in ROWS.items():
        ckpt = f"ckpt_path={runs / 'train' / source / 'checkpoints' / 'last.ckpt'}"
        tail = ["logger=none"]
        plan.append(["test", ckpt, *method, *delay(0), *SYNCHRONISED, *tail, f"hydra.run.dir={runs / 'timing' / f'{row}-synchronised'}"])
        for ms in delays:
            plan.append(["test", ckpt, *method, *delay(ms), *PHASES, *tail, f"hydra.run.dir={runs / 'timing' / f'{row}-phases-{ms}ms'}"])
    return plan


def main(argv: Optional[Sequence[str]] = None) -> int:
    return serial_main(argv, "python -m latcoop.bench.timing", __doc__.splitlines()[0], "docs/results/timing", "timing", steps)[1]

if __name__ == "__main__":
    sys.exit(main())
