"""Every results.json says how much of its split it evaluated (``<split>/frames``, the trainer's
``limit_*_batches``), and ``latcoop report`` refuses to put a partial evaluation beside a full one."""

from __future__ import annotations

import json

from latcoop.cli.main import main

QUICK = ["data=random", "data.grid.cell=2.0", "logger=none", "untrained=true", "channel=fixed", "channel.tau=1"]


def test_a_partial_evaluation_is_recorded_and_never_reported_beside_a_full_one(tmp_path, capsys):
    runs = tmp_path / "runs"
    for name, limit in (("part", 1), ("more", 2)):
        assert main(["test", *QUICK, f"trainer.limit_test_batches={limit}", f"hydra.run.dir={runs / name}"]) == 0
    part, more = (json.loads((runs / n / "results.json").read_text()) for n in ("part", "more"))
    assert part["protocol"]["limit_batches"]["test"] == 1 and more["protocol"]["limit_batches"]["test"] == 2
    assert 0 < part["metrics"]["test/frames"] < more["metrics"]["test/frames"]
    capsys.readouterr()
    assert main(["report", str(runs)]) == 2
    err = capsys.readouterr().err.strip()
    assert "different parts of the test split" in err and len(err.splitlines()) == 1
    assert not (runs / "report.csv").exists()
    assert main(["report", str(runs), "mixed=true"]) == 0
    assert "frames" in (runs / "report.csv").read_text().splitlines()[0]
