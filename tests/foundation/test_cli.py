"""The CLI through main(argv): fit, test from a checkpoint, multirun, config, plugins, and bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from latcoop.cli.main import main

QUICK = ["data=random", "data.grid.cell=2.0", "logger=csv"]


def run_folders(root: Path) -> list[Path]:
    return sorted(p.parent for p in root.rglob("results.json"))


def test_fit_fast_dev_run_writes_a_run_folder(isolated_runs):
    assert main(["fit", *QUICK, "trainer=debug"]) == 0
    (folder,) = run_folders(isolated_runs)
    assert (folder / "config.yaml").is_file()
    results = json.loads((folder / "results.json").read_text())
    assert results["components"]["fuser"] == "disconet"
    assert results["protocol"]["channel"]["name"]


def test_fit_then_test_rebuilds_the_model_from_the_checkpoint(isolated_runs):
    train = [*QUICK, "fuser=mean", "trainer.max_epochs=1", "trainer.limit_train_batches=2", "trainer.limit_val_batches=1", "trainer.limit_test_batches=1"]
    assert main(["fit", *train]) == 0
    (fit_folder,) = run_folders(isolated_runs)
    last = fit_folder / "checkpoints" / "last.ckpt"
    assert last.is_file() and (fit_folder / "metrics.csv").is_file()
    # No fuser override: the checkpoint's fuser (mean) must be used, not the default (disconet).
    assert main(["test", f"ckpt_path={last}", "logger=csv", "trainer.limit_test_batches=1"]) == 0
    test_folder = next(f for f in run_folders(isolated_runs) if f != fit_folder)
    results = json.loads((test_folder / "results.json").read_text())
    assert results["task"] == "test"
    assert results["components"]["fuser"] == "mean"
    assert {"test/ap@0.5", "test/ap@0.7"} <= set(results["metrics"])


def test_a_tag_names_the_variant_in_results(isolated_runs):
    assert main(["fit", *QUICK, "trainer=debug", "tag=nowarp"]) == 0
    (folder,) = run_folders(isolated_runs)
    assert json.loads((folder / "results.json").read_text())["method"] == "bev_unet/disconet+none/anchor [nowarp]"


def test_the_ap_protocol_is_set_at_test_time(isolated_runs, tmp_path):
    """`metric.*` on a test command changes the AP protocol, whatever the checkpoint was trained with."""
    assert main(["fit", *QUICK, "fuser=mean", "trainer=debug", f"hydra.run.dir={tmp_path / 'trained'}"]) == 0
    ckpt = tmp_path / "trained" / "checkpoints" / "last.ckpt"
    args = ["test", f"ckpt_path={ckpt}", "logger=none", "trainer.limit_test_batches=1", "metric.sort=frame", "metric.iou_thresholds=[0.4]"]
    assert main(args) == 0
    (folder,) = [f for f in run_folders(isolated_runs) if "trained" not in str(f)]
    results = json.loads((folder / "results.json").read_text())
    assert results["protocol"]["metric"]["sort"] == "frame"
    assert results["protocol"]["metric"]["iou_thresholds"] == [0.4]
    assert "test/ap@0.4" in results["metrics"] and "test/ap@0.5" not in results["metrics"]


def test_multirun_flag_anywhere_creates_one_folder_per_option(isolated_runs):
    assert main(["fit", "fuser=mean,max", *QUICK, "-m", "trainer=debug"]) == 0
    folders = run_folders(isolated_runs / "multirun")
    assert len(folders) == 2
    fusers = {json.loads((f / "results.json").read_text())["components"]["fuser"] for f in folders}
    assert fusers == {"mean", "max"}


def test_unknown_group_option_lists_the_choices(capsys):
    assert main(["fit", "fuser=discnet"]) == 2
    err = capsys.readouterr().err
    assert "Unknown fuser option 'discnet'" in err and "Did you mean 'disconet'?" in err
    assert "v2vnet" in err and len(err.strip().splitlines()) == 1


def test_missing_checkpoint_is_one_line_and_non_zero(capsys, tmp_path):
    missing = tmp_path / "nope.ckpt"
    assert main(["test", f"ckpt_path={missing}", *QUICK]) != 0
    err = capsys.readouterr().err.strip()
    assert str(missing) in err and "not found" in err
    assert "Traceback" not in err


class _RunsCode:
    """Unpickling this would create ``marker`` (what a malicious checkpoint could do instead)."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (Path.touch, (self.marker,))


def test_checkpoint_that_would_run_code_is_refused_without_running_it(capsys, tmp_path):
    import torch

    marker, crafted = tmp_path / "ran", tmp_path / "crafted.ckpt"
    torch.save({"state_dict": {}, "payload": _RunsCode(marker)}, crafted)
    assert main(["test", f"ckpt_path={crafted}", *QUICK]) != 0
    err = capsys.readouterr().err.strip()
    assert not marker.exists()
    assert "was refused" in err and str(crafted) in err and "Traceback" not in err


def test_wrong_typed_override_is_a_clear_error(capsys):
    assert main(["fit", *QUICK, "trainer.max_epochs=abc"]) == 2
    err = capsys.readouterr().err
    assert "trainer.max_epochs='abc'" in err and "Traceback" not in err


def test_unknown_command_lists_commands(capsys):
    assert main(["fitt"]) == 2
    assert "Did you mean 'fit'?" in capsys.readouterr().err


def test_config_prints_the_composed_config(capsys):
    assert main(["config", "fuser=v2vnet"]) == 0
    out = capsys.readouterr().out
    assert "name: v2vnet" in out and "task: fit" in out


def test_plugins_lists_every_group(capsys):
    assert main(["plugins"]) == 0
    out = capsys.readouterr().out
    for expected in ("encoder", "compensator", "fuser", "head", "disconet", "bev_unet", "latcoop"):
        assert expected in out


@pytest.mark.parametrize("argv", [["--help"], []])
def test_help(argv, capsys):
    assert main(argv) == 0
    out = capsys.readouterr().out
    for command in ("latcoop fit", "latcoop validate", "latcoop test", "latcoop predict", "latcoop report", "latcoop show", "latcoop data stats", "latcoop data check"):
        assert command in out, command


def test_version(capsys):
    import latcoop

    assert main(["--version"]) == 0
    assert capsys.readouterr().out.startswith(f"latcoop {latcoop.__version__} (torch ")


def _start_at(barrier_path: str, start: float, out: str) -> None:
    import time as _time

    from latcoop.run.launch import unique_run_dir

    _time.sleep(max(0.0, start - _time.time()))
    Path(out).write_text(str(unique_run_dir(Path(barrier_path) / "fit" / "2026-12-16_20-00-00")))


def test_runs_started_in_the_same_instant_get_their_own_folders(tmp_path):
    import multiprocessing
    import time

    start = time.time() + 1.0  # both processes create the same folder name at the same moment
    context = multiprocessing.get_context("spawn")
    outs = [tmp_path / f"out{i}.txt" for i in range(2)]
    workers = [context.Process(target=_start_at, args=(str(tmp_path), start, str(o))) for o in outs]
    for w in workers:
        w.start()
    for w in workers:
        w.join(60)
    folders = {o.read_text() for o in outs}
    assert len(folders) == 2 and all(Path(f).is_dir() for f in folders)


def test_two_fits_in_one_second_write_two_folders_and_failed_runs_leave_none(isolated_runs):
    assert main(["fit", *QUICK, "trainer=debug", "fuser=mean"]) == 0
    assert main(["fit", *QUICK, "trainer=debug", "fuser=max"]) == 0
    fuser_of = {json.loads((f / "results.json").read_text())["components"]["fuser"] for f in run_folders(isolated_runs)}
    assert fuser_of == {"mean", "max"}
    before = sorted(isolated_runs.rglob("*"))
    assert main(["fit", *QUICK, "trainer.max_epochs=abc"]) == 2
    assert sorted(isolated_runs.rglob("*")) == before  # nothing left behind by the failed run


@pytest.mark.parametrize("task", ["test", "validate", "predict"])
def test_evaluating_without_a_checkpoint_is_refused_unless_asked(task, capsys, isolated_runs):
    assert main([task, *QUICK]) == 2
    err = capsys.readouterr().err
    assert "ckpt_path=" in err and "untrained=true" in err and "Traceback" not in err
    assert not run_folders(isolated_runs) and not list(isolated_runs.rglob("config.yaml"))
    limit = {"test": "trainer.limit_test_batches=1", "validate": "trainer.limit_val_batches=1"}.get(task, "data.samples=2")
    assert main([task, *QUICK, "untrained=true", limit]) == 0
    assert len(run_folders(isolated_runs)) == 1


@pytest.mark.parametrize("typo", ["compensater=syncnet", "+compensater=syncnet", "+fusre=mean"])
def test_misspelt_group_is_caught_before_hydra_advises_a_plus(typo, capsys, isolated_runs):
    assert main(["fit", *QUICK, "trainer=debug", typo]) == 2
    err = capsys.readouterr().err
    assert "not a config group; did you mean" in err and "Traceback" not in err
    assert not run_folders(isolated_runs)


def test_top_level_keys_are_not_taken_for_typos(isolated_runs):
    assert main(["fit", *QUICK, "trainer=debug", "untrained=false", "seed=3"]) == 0


def test_a_compensator_beside_a_fuser_that_ignores_neighbours_is_refused(capsys):
    assert main(["fit", *QUICK, "trainer=debug", "fuser=single", "compensator=syncnet"]) == 2
    assert "ignores the neighbours" in capsys.readouterr().err


def test_a_preset_that_names_its_own_run_folder_keeps_it(tmp_path):
    from latcoop.run.launch import run_dir_overrides

    overrides, created = run_dir_overrides("fit", ["experiment=demo", f"runs_dir={tmp_path}"], multirun=False)
    assert created is None and not any(o.startswith("hydra.run.dir=") for o in overrides)
    overrides, created = run_dir_overrides("fit", ["data=tiny", f"runs_dir={tmp_path}"], multirun=False)
    assert created is not None and created.parent == tmp_path / "fit"


def test_printing_the_config_leaves_no_run_folder(isolated_runs, capsys):
    assert main(["config", *QUICK, "fuser=mean"]) == 0
    assert "fuser" in capsys.readouterr().out
    assert not [p for p in isolated_runs.rglob("*") if p.is_dir()]
