"""`make benchmark-stream`: `latcoop stream` of the benchmark's trained models, one after another
on an otherwise idle machine (the wall times per ego frame are the point), then their report.

Every message is delayed by the paper's random latency (``channel=exponential``, mean 5 frames =
1 s, drawn per message) or by bursty links (``channel=gilbert_elliott``), and the main rows again
in the manner of CoBEVFlow's benchmark: every agent's sensor at its own random phase
(``data.timing.phase=random``), real-valued delays (``channel.continuous=true``) of 100, 300, 500 ms
and 1 s expected, so messages arrive at irregular intervals (``ap_vs_delay.png``). It reuses `make
benchmark`'s single-agent, DiscoNet and `make benchmark-objects`' ``bev_flow`` end-to-end runs.

    python -m latcoop.bench.stream [--runs runs/benchmark] [--out docs/results/stream] [--print]
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Optional

from latcoop.bench.serial import serial_main

# run name -> (the training run whose checkpoint it streams, overrides)
STREAMS = {
    "single-exponential": ("single", ["channel=exponential"]),
    "disconet-exponential": ("disconet", ["channel=exponential"]),
    "disconet_bev_flow_e2e-exponential": ("bev_flow_e2e", ["channel=exponential"]),
    # its twin: the same weights with the compensator bypassed (what the compensator itself adds)
    "disconet_bev_flow_e2e_bypassed-exponential": ("bev_flow_e2e", ["channel=exponential", "model.bypass_compensator=true"]),
    # every message exactly 5 frames late: the window test's samples, so its AP (the equivalence)
    "disconet_bev_flow_e2e-fixed5": ("bev_flow_e2e", ["channel=fixed", "channel.tau=5"]),
    "late-exponential": ("single", ["method=late", "channel=exponential"]),
    "late_kalman_heading-exponential": ("single", ["method=late_kalman_heading", "channel=exponential"]),
    "late_kalman_heading_memory8-exponential": ("single", ["method=late_kalman_heading", "compensator.memory=8", "channel=exponential"]),
    # the stateful design chosen on validation (stream_split=val): a filter that forgets fast
    # (process noise 64), over the last 8 received messages, beside its window-only self
    "late_kalman_heading_q64-exponential": ("single", ["method=late_kalman_heading", "compensator.process_noise=64", "channel=exponential"]),
    "late_kalman_heading_q64_memory8-exponential": ("single", ["method=late_kalman_heading", "compensator.process_noise=64", "compensator.memory=8", "channel=exponential"]),
    "disconet_bev_flow_e2e-gilbert_elliott": ("bev_flow_e2e", ["channel=gilbert_elliott"]),
    "disconet_bev_flow_e2e_bypassed-gilbert_elliott": ("bev_flow_e2e", ["channel=gilbert_elliott", "model.bypass_compensator=true"]),
    "disconet-gilbert_elliott": ("disconet", ["channel=gilbert_elliott"]),
}
# CoBEVFlow's expected delays, 100, 300 and 500 ms, and 1 s (exponential per message, mean 0.5 /
# 1.5 / 2.5 / 5 frames, real-valued), with random sensor phases: AP against the expected delay
SWEEP_MEANS = (0.5, 1.5, 2.5, 5.0)
SWEEP_WORLD = ["data.timing.phase=random", "channel=exponential", "channel.continuous=true"]
# swept row -> (its training run, its method overrides)
SWEPT = {
    "single": ("single", []),
    "disconet": ("disconet", []),
    "disconet_bev_flow_e2e": ("bev_flow_e2e", []),
    "disconet_bev_flow_e2e_bypassed": ("bev_flow_e2e", ["model.bypass_compensator=true"]),  # its twin
    "disconet_bev_flow": ("bev_flow", []),  # two-stage: the frozen DiscoNet's fuser and head ("disconet" is its twin)
    "late": ("single", ["method=late"]),
    "late_kalman_heading": ("single", ["method=late_kalman_heading"]),
}
STREAMS.update({
    f"{row}-phases-exponential{mean:g}": (source, [*method, *SWEEP_WORLD, f"channel.mean={mean}"])
    for row, (source, method) in SWEPT.items() for mean in SWEEP_MEANS
})


def steps(runs: Path) -> list[list[str]]:
    """The latcoop command lines, run folders under ``<runs>/stream``."""
    return [
        ["stream", f"ckpt_path={runs / 'train' / source / 'checkpoints' / 'last.ckpt'}", *extra, "logger=none",
         f"hydra.run.dir={runs / 'stream' / name}"]
        for name, (source, extra) in STREAMS.items()
    ]


def main(argv: Optional[Sequence[str]] = None) -> int:
    args, code = serial_main(argv, "python -m latcoop.bench.stream", __doc__.splitlines()[0], "docs/results/stream", "stream", steps)
    if code == 0 and not args.print:
        print(f"plot: {plot_against_delay(args.out)}")
    return code

def plot_against_delay(out: Path) -> Path:
    """AP@0.5 of each swept row against the expected delay per message (ms), from report.csv."""
    import csv

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from latcoop.core.files import save_figure
    from latcoop.latency.frames import FRAME_S

    rows = {r["run"]: r for r in csv.DictReader((out / "report.csv").open())}
    fig, ax = plt.subplots(figsize=(6, 4))
    for row in SWEPT:
        points = [(1000 * FRAME_S * mean, 100 * float(rows[name]["ap@0.5"]))
                  for mean, name in [(m, f"{row}-phases-exponential{m:g}") for m in SWEEP_MEANS] if name in rows]
        if points:
            ax.plot(*zip(*points, strict=True), marker="o", label=row)
    ax.set_xlabel("expected delay per message (ms; exponential, real-valued, random sensor phases)")
    ax.set_ylabel("AP@0.5 (%), latcoop stream")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save_figure(fig, out / "ap_vs_delay.png")


if __name__ == "__main__":
    sys.exit(main())
