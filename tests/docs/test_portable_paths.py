"""Committed pages and logs are read on other machines: none holds an absolute path of the machine
that wrote it (the benchmark writes ``<runs>``, ``.`` and ``~``: ``latcoop.core.files.portable``)."""

from __future__ import annotations

import re
from pathlib import Path

from latcoop.core.files import portable

REPO = Path(__file__).resolve().parents[2]
# where machines keep their checkouts, runs and temporary folders
ABSOLUTE = re.compile(r"(?<![\w.<~>-])/(?:work|tmp|root|home|Users|scratch)/[\w.-]")


def committed_text(folder: Path):
    for path in sorted(folder.rglob("*")):
        if path.is_file() and path.suffix not in (".png", ".gif", ".jpg", ".ckpt", ".pt"):
            try:
                yield path, path.read_text()
            except UnicodeDecodeError:
                continue


def test_no_committed_page_holds_an_absolute_path():
    found = [
        f"{path.relative_to(REPO)}:{text[: m.start()].count(chr(10)) + 1}: {m.group(0)}..."
        for folder in (REPO / "docs", REPO / "research")
        for path, text in committed_text(folder)
        for m in [ABSOLUTE.search(text)]
        if m
    ]
    assert not found, "absolute paths in committed files:\n" + "\n".join(found[:20])


def test_portable_writes_placeholders_for_this_machine(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    runs = tmp_path / "elsewhere" / "runs"
    text = f"ckpt {runs}/train/a.ckpt, out {tmp_path}/docs/x, cache {Path.home()}/.cache/latcoop, keep {tmp_path}2/x"
    assert portable(text, runs=runs) == f"ckpt <runs>/train/a.ckpt, out ./docs/x, cache ~/.cache/latcoop, keep {tmp_path}2/x"
