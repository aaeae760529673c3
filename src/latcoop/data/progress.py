"""Progress over long data preparation: a rich bar in a terminal, about ten log lines elsewhere
(a pipe, a CI log, nohup), so a piped `latcoop data generate` is never silent for minutes."""

from __future__ import annotations

import logging
import sys
import time
from collections.abc import Iterator, Sequence
from typing import TypeVar

from rich.progress import track

log = logging.getLogger("latcoop")
T = TypeVar("T")


def progress(items: Sequence[T], description: str) -> Iterator[T]:
    """Iterate ``items`` showing progress: a transient bar on a TTY, else a log line every tenth."""
    if sys.stdout.isatty():
        yield from track(items, description=description, transient=True)
        return
    total, start = len(items), time.perf_counter()
    every = max(1, total // 10)
    for done, item in enumerate(items, 1):
        yield item
        if done % every == 0 or done == total:
            elapsed = time.perf_counter() - start
            log.info("%s: %d/%d (%.1f s)", description, done, total, elapsed)
