"""The model zoo: trained checkpoints shipped inside latcoop, named ``zoo:<name>`` wherever a
checkpoint is taken (``ckpt_path=zoo:bev_flow_e2e``, ``model.init_from=zoo:disconet``).

``zoo/zoo.json`` lists each entry: its file, what it is, the command that trained it and the row of
a generated results page it reproduces; ``python -m latcoop.bench.zoo`` writes both from finished
benchmark runs (weights and config only: no optimiser state, no path of the machine that trained it).
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path
from typing import Any

from latcoop.core.errors import DataError
from latcoop.core.registry import unknown_choice_message

FOLDER = Path(__file__).with_name("zoo")
PREFIX = "zoo:"


@cache
def entries() -> dict[str, dict[str, Any]]:
    """name -> entry of the shipped zoo (empty when this copy of latcoop ships none)."""
    index = FOLDER / "zoo.json"
    return json.loads(index.read_text())["entries"] if index.is_file() else {}


def resolve(path: str | Path) -> Path:
    """``zoo:<name>`` -> the shipped file; any other path as it is."""
    text = str(path)
    if not text.startswith(PREFIX):
        return Path(text)
    name = text[len(PREFIX):]
    known = entries()
    if name not in known:
        raise DataError(unknown_choice_message("zoo entry", name, sorted(known)) + " (`latcoop zoo` lists them)")
    return FOLDER / known[name]["file"]
