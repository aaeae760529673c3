"""Figures that hand-written pages quote from generated files, and the check that they still agree.

A quoted figure is a Markdown link to the generated file whose title says which value it is::

    [59.1](compensation/report.csv "run=disconet_syncnet/* latency=5 ap@0.5")
    [12.2](world_stats.json "test.visible_per_frame")

For a CSV the title is ``key=value`` selectors (a glob, or a number compared as a number) that must
match exactly one row, then the column to read. For JSON it is a dotted path. A difference of two
values quotes both, separated by `` - `` (``"run=a/* latency=0 ap@0.5 - run=a/* latency=5 ap@0.5"``),
so a page that subtracts figures is checked against the unrounded values. The figure agrees
when the value, or 100 times the value (AP and shares are stored as fractions, quoted in points or
per cent), rounds to the quoted number at the quoted number of decimals. A reader clicks through
to the source; a rerun that changes the file and not the page fails the build.
"""

from __future__ import annotations

import csv
import json
import re
from dataclasses import dataclass
from fnmatch import fnmatchcase
from pathlib import Path
from typing import Optional

from doc_commands import PAGES as DOC_PAGES
from doc_commands import REPO

# The research area's pages quote their rounds' files the same way, and are checked the same way.
PAGES = [*DOC_PAGES, *sorted((REPO / "research").rglob("*.md"))]

_QUOTE = re.compile(r'\[([+\-−]?\d+(?:\.\d+)?)\s*%?\]\(([^)\s]+\.(?:csv|json))\s+"([^"]+)"\)')


@dataclass
class QuotedFigure:
    page: Path
    line: int
    text: str  # the number as written
    source: Path
    query: str

    @property
    def where(self) -> str:
        page = self.page.relative_to(REPO) if self.page.is_relative_to(REPO) else self.page
        return f"{page}:{self.line}"


def quoted_figures(pages: Optional[list[Path]] = None) -> list[QuotedFigure]:
    """Every quoted figure of README.md, docs/**/*.md and research/**/*.md (or of ``pages``)."""
    found = []
    for page in pages if pages is not None else PAGES:
        for number, line in enumerate(page.read_text().splitlines(), 1):
            for match in _QUOTE.finditer(line):
                text, target, query = match.groups()
                found.append(QuotedFigure(page, number, text, (page.parent / target).resolve(), query))
    return found


def _number(text: str) -> Optional[float]:
    try:
        return float(text)
    except ValueError:
        return None


def _from_csv(path: Path, query: str) -> float:
    *selectors, column = query.split()
    with open(path, newline="") as handle:
        rows = list(csv.DictReader(handle))
    for selector in selectors:
        key, _, wanted = selector.partition("=")
        if rows and key not in rows[0]:
            raise LookupError(f"no column {key!r} in {path.name} (columns: {', '.join(rows[0])})")
        number = _number(wanted)
        rows = [
            row for row in rows
            if (number is not None and _number(row[key]) == number) or fnmatchcase(row[key], wanted)
        ]
    if len(rows) != 1:
        raise LookupError(f"{len(rows)} rows of {path.name} match {' '.join(selectors)!r}; exactly one must")
    if column not in rows[0]:
        raise LookupError(f"no column {column!r} in {path.name}")
    return float(rows[0][column])


def _from_json(path: Path, query: str) -> float:
    value = json.loads(path.read_text())
    for key in query.split("."):
        value = value[int(key)] if isinstance(value, list) else value[key]
    return float(value)


def disagreement(figure: QuotedFigure) -> Optional[str]:
    """None when the figure agrees with its source, else why not (one line)."""
    if not figure.source.is_file():
        return f"{figure.where}: {figure.text} quotes {figure.source}, which does not exist"
    try:
        read = _from_csv if figure.source.suffix == ".csv" else _from_json
        first, _, second = figure.query.partition(" - ")
        value = read(figure.source, first) - (read(figure.source, second) if second else 0.0)
    except (LookupError, KeyError, IndexError, ValueError) as error:
        return f"{figure.where}: {figure.text} ({figure.query!r}): {error}"
    quoted = float(figure.text.replace("−", "-"))
    decimals = len(figure.text.partition(".")[2])
    tolerance = 0.5 * 10**-decimals + 1e-9
    if any(abs(candidate - quoted) <= tolerance for candidate in (value, 100 * value)):
        return None
    return (
        f"{figure.where}: the page says {figure.text}, {figure.source.name} ({figure.query!r}) holds "
        f"{value:.6g}: regenerate the page's figure from the file"
    )
