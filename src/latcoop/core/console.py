"""The console: latcoop's log handler (for processes where Hydra did not set up logging) and how metrics print."""

from __future__ import annotations

import logging
import sys


def console_handler() -> logging.Handler:
    """A stderr handler printing ``[HH:MM:SS][latcoop] message``."""
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("[%(asctime)s][latcoop] %(message)s", "%H:%M:%S"))
    return handler


def format_metric(name: str, value: float) -> str:
    """A metric as the documents write it: AP in per cent (``ap@0.5`` 0.7598 -> ``76.0 %``), byte
    and frame counts as whole numbers (``131,072``), anything else to four decimals."""
    leaf = name.split("/", 1)[-1]  # without the stage: ap@0.5, ap@0.5/0-10m, bytes_per_message
    if leaf.startswith("ap@"):
        return f"{100 * value:.1f} %"
    if leaf.startswith(("bytes", "frames")):
        return f"{round(value):,}"
    return f"{value:.4f}"
