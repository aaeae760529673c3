"""Every `latcoop ...` command in README.md and docs/ composes: a renamed key or option breaks the
build, not a reader. Training commands are composed (as `latcoop config` would), not run."""

from __future__ import annotations

import sys
from functools import cache
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from doc_commands import REPO, DocCommand, doc_commands  # noqa: E402

from latcoop.cli import demo  # noqa: E402
from latcoop.cli.main import COMMANDS, check_choices  # noqa: E402

COMMANDS_FOUND = doc_commands()
# Components of the plugin examples in docs/plugins.md: registered only where the example package is installed.
PLUGIN_ONLY = ("myflow", "linear", "gated")
DATA_ACTIONS = ("generate", "show", "stats", "check")


def _overrides(args: list[str], multirun: bool, options: tuple[str, ...] = ()) -> list[str]:
    """The config overrides of a command line: sweeps reduced to their first value, Hydra's own
    settings (run folders, launchers) left to Hydra, command options (out=, ...) dropped."""
    out = []
    for arg in args:
        if arg in ("-m", "--multirun") or arg.startswith(options) or "=" not in arg:
            continue
        key, value = arg.split("=", 1)
        if key.startswith("hydra"):
            if key == "hydra/launcher":
                assert (REPO / "conf" / "hydra" / "launcher" / f"{value}.yaml").is_file(), f"no launcher preset {value}"
            continue
        if multirun and "," in value and not value.startswith("["):
            value = value.split(",")[0]
        out.append(f"{key}={value}")
    return out


def _compose(overrides: list[str]) -> None:
    _compose_once(tuple(overrides))


# Many commands share their overrides (a training beside its sweep, the same recipe on several
# pages); a Hydra composition takes about a second, so each distinct list is composed once.
@cache
def _compose_once(overrides: tuple[str, ...]) -> None:
    from hydra import compose, initialize_config_module

    from latcoop.core.searchpath import register_search_path

    check_choices(list(overrides))
    register_search_path()
    with initialize_config_module("latcoop.conf", version_base="1.3"):
        compose("config", overrides=list(overrides))


def test_the_docs_hold_commands():
    pages = {c.page.name for c in COMMANDS_FOUND}
    assert {"README.md", "experiments.md", "datasets.md", "scaling.md", "world.md"} <= pages
    assert len(COMMANDS_FOUND) > 40


@pytest.mark.parametrize("command", COMMANDS_FOUND, ids=lambda c: c.where)
def test_doc_command_composes(command: DocCommand):
    args = command.argv()
    verb, rest = args[0], args[1:]
    assert verb in (*COMMANDS, "--help", "--version"), f"{command.where}: unknown command {verb!r}"
    if any(name in command.text for name in PLUGIN_ONLY):
        pytest.skip("a plugin example's component")
    if verb in ("fit", "validate", "test", "predict", "stream", "config"):
        _compose(_overrides(rest, multirun="-m" in rest or "--multirun" in rest))
    elif verb == "data":
        assert rest and rest[0] in DATA_ACTIONS, f"{command.where}: unknown data action in {command.text!r}"
        _compose(_overrides(rest[1:], multirun=False, options=("out=", "split=", "scene=")))


@pytest.mark.parametrize("step", demo.steps("somewhere/runs"), ids=lambda s: " ".join(s[:2]))
def test_the_demo_steps_compose_and_write_under_the_runs_folder(step):
    verb, rest = step[0], step[1:]
    assert verb in COMMANDS
    if verb == "report":
        assert rest[0].startswith("somewhere/runs/demo/")
        return
    assert "runs_dir=somewhere/runs" in rest
    paths = [a.split("=", 1)[1] for a in rest if "/" in a]
    assert paths and all(p.startswith("somewhere/runs") for p in paths if not p.startswith("zoo:")), paths
    _compose(_overrides(rest, multirun="-m" in rest))


def test_the_demo_prints_its_steps_and_stops_at_a_failing_one(capsys, monkeypatch):
    assert demo.main(["--print", "--runs", "r"]) == 0
    assert capsys.readouterr().out.splitlines() == ["latcoop " + " ".join(s) for s in demo.steps("r")]
    ran = []
    monkeypatch.setattr("latcoop.cli.main.main", lambda argv: ran.append(argv) or (2 if len(ran) == 2 else 0))
    assert demo.main(["--runs", "r"]) == 2
    assert ran == demo.steps("r")[:2]  # the test steps never start without their checkpoint
