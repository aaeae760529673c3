"""Hand-written pages quote generated figures by link (tests/docs/quoted_figures.py): each must
still equal its source, so a rerun that changes a result and not the prose fails the build."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from quoted_figures import disagreement, quoted_figures  # noqa: E402

FIGURES = quoted_figures()


def test_the_results_pages_quote_their_figures():
    # The findings page carries most quotes; if the link form stops parsing, this fails, not silence.
    quoting = {figure.page.name for figure in FIGURES}
    assert "findings.md" in quoting, "docs/results/findings.md quotes no figure by link"
    assert sum(figure.page.name == "findings.md" for figure in FIGURES) >= 20


@pytest.mark.parametrize("figure", FIGURES, ids=[figure.where for figure in FIGURES])
def test_quoted_figure_equals_its_source(figure):
    problem = disagreement(figure)
    assert problem is None, problem


def test_a_wrong_figure_is_caught(tmp_path):
    (tmp_path / "r.csv").write_text("run,latency,ap@0.5\na/0,0.0,0.754\na/1,5.0,0.507\nb/1,5.0,0.591\n")
    (tmp_path / "s.json").write_text('{"test": {"share": [0.293, 0.083]}}')
    page = tmp_path / "page.md"
    page.write_text(
        'DiscoNet [75.4](r.csv "run=a/* latency=0 ap@0.5"), [0.507](r.csv "run=a/* latency=5 ap@0.5"),\n'
        'SyncNet [59.2](r.csv "run=b/* ap@0.5"), share [8.3 %](s.json "test.share.1"),\n'
        'ambiguous [50.7](r.csv "latency=5 ap@0.5"), missing [1.0](gone.csv "x"), [1](r.csv "nope=1 ap@0.5")\n'
        'loss [24.7](r.csv "run=a/0 ap@0.5 - run=a/1 ap@0.5"), rounded first [24.6](r.csv "run=a/0 ap@0.5 - run=a/1 ap@0.5")\n'
    )
    figures = quoted_figures([page])
    assert [figure.text for figure in figures] == ["75.4", "0.507", "59.2", "8.3", "50.7", "1.0", "1", "24.7", "24.6"]
    problems = [disagreement(figure) for figure in figures]
    assert problems[:2] == [None, None] and problems[3] is None
    assert "holds 0.591" in problems[2]
    assert "2 rows" in problems[4]
    assert "does not exist" in problems[5]
    assert "no column 'nope'" in problems[6]
    assert problems[7] is None and "holds 0.247" in problems[8]  # 75.4 - 50.7 = 24.7, never 24.6
