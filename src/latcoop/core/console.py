"""latcoop's console log handler, for processes where Hydra did not set up logging."""

from __future__ import annotations

import logging
import sys


def console_handler() -> logging.Handler:
    """A stderr handler printing ``[HH:MM:SS][latcoop] message``."""
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("[%(asctime)s][latcoop] %(message)s", "%H:%M:%S"))
    return handler
