"""`make benchmark-stream`: `latcoop stream` of the benchmark's trained models, one after another
on an otherwise idle machine (the wall times per ego frame are the point), then their report.

Every message is delayed by the paper's random latency (``channel=exponential``, mean 5 frames =
1 s, drawn per message) or by bursty links (``channel=gilbert_elliott``). It reuses `make
benchmark`'s single-agent, DiscoNet and `make benchmark-objects`' ``bev_flow`` end-to-end runs.

    python -m latcoop.bench.stream [--runs runs/benchmark] [--out docs/results/stream] [--print]
"""

from __future__ import annotations

import argparse
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Optional

# run name -> (the training run whose checkpoint it streams, overrides)
STREAMS = {
    "single-exponential": ("single", ["channel=exponential"]),
    "disconet-exponential": ("disconet", ["channel=exponential"]),
    "disconet_bev_flow_e2e-exponential": ("bev_flow_e2e", ["channel=exponential"]),
    "late-exponential": ("single", ["method=late", "channel=exponential"]),
    "late_kalman_heading-exponential": ("single", ["method=late_kalman_heading", "channel=exponential"]),
    "late_kalman_heading_memory8-exponential": ("single", ["method=late_kalman_heading", "compensator.memory=8", "channel=exponential"]),
    "disconet_bev_flow_e2e-gilbert_elliott": ("bev_flow_e2e", ["channel=gilbert_elliott"]),
    "disconet-gilbert_elliott": ("disconet", ["channel=gilbert_elliott"]),
}


def steps(runs: Path) -> list[list[str]]:
    """The latcoop command lines, run folders under ``<runs>/stream``."""
    return [
        ["stream", f"ckpt_path={runs / 'train' / source / 'checkpoints' / 'last.ckpt'}", *extra, "logger=none",
         f"hydra.run.dir={runs / 'stream' / name}"]
        for name, (source, extra) in STREAMS.items()
    ]


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m latcoop.bench.stream", description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=Path("runs/benchmark"), help="make benchmark's runs folder")
    parser.add_argument("--out", type=Path, default=Path("docs/results/stream"), help="where the report goes")
    parser.add_argument("--print", action="store_true", help="print the steps as latcoop commands and exit")
    args = parser.parse_args(argv)
    from latcoop.cli.main import main as latcoop

    for step in steps(args.runs):
        print("latcoop " + shlex.join(step), flush=True)
        done = (Path(step[-1].split("=", 1)[1]) / "results.json").is_file()
        if args.print or done:  # a finished stream is reused
            continue
        code = latcoop(step)
        if code:
            return code
    return 0 if args.print else latcoop(["report", str(args.runs / "stream"), f"out={args.out}"])


if __name__ == "__main__":
    sys.exit(main())
