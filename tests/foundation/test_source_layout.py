"""Small files with one purpose: a module of src/latcoop over 300 lines says why in a comment on
its first line (``# Over 300 lines: ...``)."""

from __future__ import annotations

from pathlib import Path

import latcoop

ROOT = Path(latcoop.__file__).parent
LIMIT = 300


def test_long_modules_say_why():
    unexplained = [
        str(path.relative_to(ROOT.parent))
        for path in sorted(ROOT.rglob("*.py"))
        if len(lines := path.read_text().splitlines()) > LIMIT and not lines[0].startswith("# Over 300 lines: ")
    ]
    assert not unexplained, f"over {LIMIT} lines without a first-line '# Over 300 lines: <why>' comment: {unexplained}"

