"""Shared bits of the scaling tests: tiny-world training overrides and reading run folders."""

from __future__ import annotations

import json
from pathlib import Path

# The tiny world, a fast fuser, CSV logs only; one epoch of 3 steps. Test split: 26 samples, so
# 2 DDP ranks get 13 each and no sample is duplicated to even out the shards.
TINY = [
    "data=tiny",
    "fuser=mean",
    "logger=csv",
    "deterministic=true",
    "trainer.max_epochs=1",
    "trainer.limit_train_batches=3",
    "trainer.limit_val_batches=2",
    # A 3-step model scores about 0.01: keep every box so AP is small but not 0 (a real ranking).
    "head.score_threshold=0.001",
]


def results(root: Path) -> list[dict]:
    """results.json of every run folder under ``root``, with the folder added, oldest first."""
    found = []
    for path in sorted(root.rglob("results.json"), key=lambda p: p.stat().st_mtime):
        data = json.loads(path.read_text())
        data["folder"] = path.parent
        found.append(data)
    return found
