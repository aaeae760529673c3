"""Every `latcoop ...` command written in README.md and docs/*.md, with where it stands."""

from __future__ import annotations

import re
import shlex
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
PAGES = [REPO / "README.md", *sorted((REPO / "docs").rglob("*.md"))]
_START = re.compile(r"(?:^|[\s`(])(?:\.venv/bin/|\$\(BIN\)/)?latcoop (?=[a-z-])")
_PLACEHOLDER = re.compile(r"<[^>]*>|\.\.\.|\$\w+|\$\{|…|\[same")


@dataclass
class DocCommand:
    page: Path
    line: int
    text: str  # the command after `latcoop`

    @property
    def where(self) -> str:
        return f"{self.page.relative_to(REPO)}:{self.line}"

    def argv(self) -> list[str]:
        return shlex.split(self.text, comments=True)


def _joined(lines: list[str]) -> list[tuple[int, str]]:
    """Lines of a code block with backslash continuations joined: (first line number, text)."""
    out, current, first = [], "", 0
    for number, line in lines:
        if not current:
            first = number
        if line.rstrip().endswith("\\"):
            current += line.rstrip()[:-1] + " "
            continue
        out.append((first, current + line))
        current = ""
    return out


def doc_commands() -> list[DocCommand]:
    """Commands in fenced code blocks (one per line, continuations joined) and in inline code
    spans; ones holding placeholders (`<date>`, `...`, shell variables) are left out."""
    found = []
    for page in PAGES:
        text = page.read_text()
        in_block, block, python = False, [], False
        for number, line in enumerate(text.splitlines(), 1):
            if line.lstrip().startswith("```"):
                if in_block and not python:  # a Python block's `latcoop` is a module, not a command
                    for first, joined in _joined(block):
                        found += _from_text(page, first, joined, whole_line=True)
                in_block, block, python = not in_block, [], line.strip() == "```python"
                continue
            if in_block:
                block.append((number, line))
            else:
                for span in re.findall(r"`([^`]+)`", line):
                    found += _from_text(page, number, span, whole_line=True)
    return found


def _from_text(page: Path, number: int, text: str, whole_line: bool) -> list[DocCommand]:
    match = _START.search(text)
    if not match:
        return []
    command = text[match.end():].split("  #")[0].split(" # ")[0].strip()
    command = re.split(r"\s(?:&&|\||;|>)\s", command)[0].strip()
    if not command or _PLACEHOLDER.search(command):
        return []
    return [DocCommand(page, number, command)]
