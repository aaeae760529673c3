"""`make demo`: the main job on the embedded world, then the story from the zoo.

1. ``latcoop fit experiment=demo``: DiscoNet trained for one epoch on part of the default world (what
   a user's training looks like, end to end), tested with every message 0 and 5 frames (1 s) late.
2. The zoo's fully trained models on the default world's test split (4 batches): DiscoNet at 0 and 5
   frames, and the compensator latcoop recommends (``bev_flow`` end to end) at 5 beside the same
   weights with it bypassed: what latency takes and what the compensator itself wins back.

    python -m latcoop.cli.demo [--runs runs]    # what `make demo` runs
    python -m latcoop.cli.demo --print          # the same steps as latcoop commands, to copy

The steps are ordinary latcoop commands (printed as they start), run in one Python process: each
process start imports Lightning, about 6 s on a 2-core machine.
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
    fit, zoo = f"{runs}/demo/fit/checkpoints/last.ckpt", ["trainer.limit_test_batches=4", "logger=none", *place]
    late = ["channel=fixed", "channel.tau=5"]
    return [
        ["fit", "experiment=demo", *place],
        ["test", "-m", f"ckpt_path={fit}", "channel=fixed", "channel.tau=0,5", "logger=none",
         f"hydra.sweep.dir={runs}/demo/trained/disconet", *place],
        ["test", "-m", "ckpt_path=zoo:disconet", "channel=fixed", "channel.tau=0,5", f"hydra.sweep.dir={runs}/demo/zoo/disconet", *zoo],
        ["test", "ckpt_path=zoo:bev_flow_e2e", *late, f"hydra.run.dir={runs}/demo/zoo/bev_flow_e2e", *zoo],
        ["test", "ckpt_path=zoo:bev_flow_e2e", *late, "model.bypass_compensator=true",
         f"hydra.run.dir={runs}/demo/zoo/bev_flow_e2e_bypassed", *zoo],
        ["report", f"{runs}/demo/trained"],
        ["report", f"{runs}/demo/zoo"],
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
