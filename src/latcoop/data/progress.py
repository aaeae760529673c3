"""Progress over long data preparation: a rich bar in a terminal, about ten log lines elsewhere
(a pipe, a CI log, nohup), so a piped `latcoop data generate` is never silent for minutes."""

from __future__ import annotations

import logging
import sys
import time
from collections.abc import Iterable, Iterator
from typing import Optional, TypeVar

from rich.progress import track

log = logging.getLogger("latcoop")
T = TypeVar("T")


def progress(items: Iterable[T], description: str, quiet_s: float = 2.0, total: Optional[int] = None) -> Iterator[T]:
    """Iterate ``items`` (``total`` of them: ``len(items)`` unless given) showing progress: a transient
    bar on a TTY, else a log line every tenth, once the work has taken ``quiet_s`` seconds
    (checking a warm cache stays silent)."""
    total = len(items) if total is None else int(total)
    if sys.stdout.isatty():
        yield from track(items, description=description, total=total, transient=True)
        return
    start = time.perf_counter()
    every, logged = max(1, total // 10), False
    for done, item in enumerate(items, 1):
        yield item
        elapsed = time.perf_counter() - start
        if (done % every == 0 or done == total) and (elapsed >= quiet_s or (logged and done == total)):
            log.info("%s: %d/%d (%.1f s)", description, done, total, elapsed)
            logged = True
