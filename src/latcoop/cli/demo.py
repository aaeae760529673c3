"""`make demo`: train DiscoNet, then BEV flow's estimator on it (``bev_flow``: the objects of the
late messages moved along their estimated motion); test DiscoNet at latency 0 and 5 frames and
DiscoNet + BEV flow at 5; print the report table.

    python -m latcoop.cli.demo [--runs runs]    # what `make demo` runs
    python -m latcoop.cli.demo --print          # the same steps as latcoop commands, to copy

The steps are ordinary latcoop commands (printed as they start), run in one Python process: each
process start imports Lightning, about 6 s on a 2-core machine, and the demo has five steps.
"""

from __future__ import annotations

import argparse
import shlex
import shutil
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Optional


def steps(runs: str = "runs") -> list[list[str]]:
    """The demo's latcoop command lines (without the program name), run folders under ``runs``."""
    place = [f"runs_dir={runs}"]
    fit, compensated = f"{runs}/demo/fit/checkpoints/last.ckpt", f"{runs}/demo/bev_flow/checkpoints/last.ckpt"
    return [
        ["fit", "experiment=demo", *place],
        ["fit", "experiment=demo_bev_flow", f"model.init_from={fit}", *place],
        ["test", "-m", f"ckpt_path={fit}", "channel=fixed", "channel.tau=0,5", "logger=none",
         f"hydra.sweep.dir={runs}/demo/latency/disconet", *place],
        ["test", f"ckpt_path={compensated}", "channel=fixed", "channel.tau=5", "logger=none",
         f"hydra.run.dir={runs}/demo/latency/disconet_bev_flow", *place],
        ["report", f"{runs}/demo/latency"],
    ]


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m latcoop.cli.demo", description=__doc__.splitlines()[0])
    parser.add_argument("--runs", default="runs", help="the runs folder (the demo's runs go to <runs>/demo/)")
    parser.add_argument("--print", action="store_true", help="print the steps as latcoop commands and exit")
    args = parser.parse_args(argv)
    from latcoop.cli.main import main as latcoop

    previous = Path(args.runs) / "demo"
    if previous.is_dir() and not args.print:  # the demo's own folders: a rerun starts afresh, never mixed with the last
        print(f"latcoop: removing the previous demo's runs in {previous}", flush=True)
        shutil.rmtree(previous)
    for step in steps(args.runs):
        print("latcoop " + shlex.join(step), flush=True)
        if args.print:
            continue
        code = latcoop(step)
        if code:
            return code
    return 0


if __name__ == "__main__":
    sys.exit(main())
