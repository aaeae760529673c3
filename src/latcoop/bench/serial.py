"""A preset of evaluation steps run one after another on an idle machine, then one report.

The command line of `make benchmark-stream` and `make benchmark-timing`: ``--runs`` (make
benchmark's runs folder, whose checkpoints the steps read), ``--out`` (the results page's folder)
and ``--print`` (the steps as latcoop commands, nothing run).
"""

from __future__ import annotations

import argparse
import shlex
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Optional

from latcoop.bench.runner import run_plan
from latcoop.core.files import atomic_write_text, portable
from latcoop.reporting.report import report_main


def serial_main(
    argv: Optional[Sequence[str]], prog: str, description: str, out: str, folder: str,
    steps: Callable[[Path], list[list[str]]],
) -> tuple[argparse.Namespace, int]:
    """Parse ``argv``, then print or run ``steps(runs)`` (run folders under ``<runs>/<folder>``)
    one at a time and report them (``mixed=true``: a preset may span worlds, each row names its
    own); (the parsed arguments, the exit code)."""
    parser = argparse.ArgumentParser(prog=prog, description=description)
    parser.add_argument("--runs", type=Path, default=Path("runs/benchmark"), help="make benchmark's runs folder")
    parser.add_argument("--out", type=Path, default=Path(out), help="where the report goes")
    parser.add_argument("--print", action="store_true", help="print the steps as latcoop commands and exit")
    args = parser.parse_args(argv)
    plan = [(Path(step[-1].split("=", 1)[1]).name, step) for step in steps(args.runs)]
    if args.print:
        for _, step in plan:
            print("latcoop " + shlex.join(step))
        return args, 0
    # one step at a time, each in its own process: wall times per ego frame are measured
    run_plan(lambda: plan, args.out / "logs", jobs=1)
    for log in (args.out / "logs").glob("*.log"):  # committed with the page: no path of this machine in them
        atomic_write_text(log, portable(log.read_text(errors="replace"), runs=args.runs))
    return args, report_main([str(args.runs / folder), f"out={args.out}", "mixed=true"])
