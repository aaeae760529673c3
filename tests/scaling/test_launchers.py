"""Hydra launcher presets: a 2-point joblib sweep, and one clear paragraph when a launcher's extra is
missing or plain DDP is asked for inside a local multirun."""

from __future__ import annotations

import importlib.util
import json

import pytest
import yaml

from latcoop.cli.main import main

QUICK = ["data=random", "data.grid.cell=2.0", "logger=csv", "trainer=debug"]


# hydra-joblib-launcher is in the dev extra, so it is always there when the tests run: no skip
def test_two_point_sweep_with_the_joblib_launcher(isolated_runs, capsys):
    assert main(["fit", "-m", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "fuser=mean,max", *QUICK]) == 0
    folders = sorted(p.parent for p in (isolated_runs / "multirun").rglob("results.json"))
    assert len(folders) == 2
    fusers = {json.loads((f / "results.json").read_text())["components"]["fuser"] for f in folders}
    assert fusers == {"mean", "max"}
    sweep = yaml.safe_load((folders[0].parent / "multirun.yaml").read_text())
    assert sweep["hydra"]["launcher"]["_target_"].endswith("JoblibLauncher")
    assert "ConfigStore schema" not in capsys.readouterr().err  # latcoop's preset shadows the plugin's quietly


@pytest.mark.parametrize(
    ("launcher", "module", "extra"),
    [("submitit_slurm", "hydra_plugins.hydra_submitit_launcher", "slurm"), ("ray", "hydra_plugins.hydra_ray_launcher", "ray")],
)
def test_missing_launcher_extra_names_the_install(launcher, module, extra, monkeypatch, capsys):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == module else real(name, *a))
    assert main(["fit", "-m", f"hydra/launcher={launcher}", *QUICK]) == 2
    err = capsys.readouterr().err.strip()
    assert f"pip install 'latcoop[{extra}]'" in err and "Traceback" not in err
    assert len(err.splitlines()) == 1


def test_a_launcher_without_multirun_is_a_note_not_an_error(monkeypatch, capsys):
    from latcoop.run.launch import check_launcher

    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: object())  # the plugin "is installed"
    check_launcher(["hydra/launcher=joblib"], multirun=False)
    err = capsys.readouterr().err
    assert err.startswith("latcoop: note: hydra/launcher=joblib only takes effect in a multirun") and "error" not in err


def test_plain_ddp_inside_a_local_multirun_is_refused_with_the_alternatives(capsys):
    # Plain DDP would re-run the whole sweep in every process; the check runs before any training.
    args = ["fit", "-m", "fuser=mean", *QUICK, "trainer=ddp_cpu", "trainer.strategy=ddp"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "trainer=ddp_spawn" in err and "submitit_slurm" in err and "Traceback" not in err
