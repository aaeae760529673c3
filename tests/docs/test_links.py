"""Every relative link of README.md, docs/ and research/ names a file or folder that exists (the
docs site leaves links beyond docs/ to this test)."""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
PAGES = [REPO / "README.md", *sorted((REPO / "docs").rglob("*.md")), *sorted((REPO / "research").rglob("*.md"))]
LINK = re.compile(r"\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")


def test_every_relative_link_resolves():
    broken = []
    for page in PAGES:
        for number, line in enumerate(page.read_text().splitlines(), 1):
            for target in LINK.findall(line):
                path = target.split("#", 1)[0]
                if not path or re.match(r"^[a-z]+:", target) or path.startswith("<"):
                    continue
                if not (page.parent / path).exists():
                    broken.append(f"{page.relative_to(REPO)}:{number}: {target}")
    assert not broken, "broken links:\n" + "\n".join(broken[:30])
