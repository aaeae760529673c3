"""The identity of a world: which synthetic town, traffic and splits a run evaluated on."""

from __future__ import annotations

import hashlib
import json
from typing import Any

_LOADING_KEYS = ("batch_size", "num_workers", "cache_dir", "supervision", "frame_s", "shuffle_seed")


def world_fingerprint(data: dict[str, Any]) -> str:
    """``<data name>-<hash>`` of the data config minus its loading keys: runs on different worlds
    (tiny, default, a changed town or split) get different fingerprints."""
    kept = {k: v for k, v in data.items() if k not in _LOADING_KEYS}
    digest = hashlib.sha1(json.dumps(kept, sort_keys=True, default=str).encode()).hexdigest()[:12]
    return f"{data.get('name', 'data')}-{digest}"
