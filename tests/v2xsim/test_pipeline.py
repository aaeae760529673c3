"""The paper preset, shrunk to the fixture's size, trains one fast_dev_run step through the CLI."""

from __future__ import annotations

import json

import latcoop.data.v2xsim  # noqa: F401  registers data/v2xsim (see the report: BUILTIN_MODULES)
from latcoop.cli.main import main


def shrunk(root, cache) -> list[str]:
    """experiment=paper_v2xsim at the fixture's grid (64 x 64 x 5, 4 agent folders, k = 3, tau <= 2)."""
    return [
        "experiment=paper_v2xsim",
        f"data.root={root}",
        f"data.cache_dir={cache}",
        "data.grid.cell=1.0",
        "data.grid.z_cells=5",
        "data.agents=4",
        "data.scenes.train=[0]",
        "data.scenes.val=[1]",
        "data.scenes.test=[5]",
        "data.max_tau=2",
        "data.batch_size=2",
        "data.num_workers=0",
        "channel.max_tau=2",
        "compensator.max_tau=2",
        "compensator.hidden=8",
        "compensator.modulation_hidden=8",
        "encoder.widths=[8,8,16]",
        "encoder.channels=16",
        "callbacks.latency_curriculum.stop=2",
        "callbacks.latency_curriculum.then_max=2",
        "logger=none",
        "trainer=debug",
    ]


def test_paper_preset_trains_one_step_on_the_fixture(v2xsim, tmp_path, isolated_runs):
    assert main(["fit", *shrunk(v2xsim.root, tmp_path / "cache")]) == 0
    (results,) = list(isolated_runs.rglob("results.json"))
    info = json.loads(results.read_text())
    assert info["components"]["compensator"] == "syncnet" and info["components"]["fuser"] == "disconet"


def test_paper_preset_has_the_paper_setting(capsys):
    """The paper's setting; the hardware is the user's to name (the paper's: one GPU, trainer=gpu)."""
    assert main(["config", "experiment=paper_v2xsim"]) == 0
    out = capsys.readouterr().out
    for line in ("cell: 0.25", "z_cells: 13", "channels: 256", "compression: 2", "history: 3", "every_n_epochs: 10"):
        assert line in out, line
    assert "precision: 32-true" in out and "max_epochs: 120" in out
    assert main(["config", "experiment=paper_v2xsim", "trainer=gpu"]) == 0
    out = capsys.readouterr().out
    assert "precision: 16-mixed" in out and "max_epochs: 120" in out


def test_missing_root_through_the_cli_is_one_clear_line(capsys, tmp_path):
    missing = tmp_path / "none"
    assert main(["fit", "experiment=paper_v2xsim", f"data.root={missing}", "trainer=debug", "logger=none"]) == 2
    err = capsys.readouterr().err
    assert str(missing) in err and "Traceback" not in err
