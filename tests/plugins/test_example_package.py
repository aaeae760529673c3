"""The example plugin package, pip-installed (regular and editable) into a temporary venv, trains."""

from __future__ import annotations

import os
import subprocess
import sysconfig
import venv
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
EXAMPLE = REPO / "examples" / "latcoop-plugin-example"
QUICK = ["data=random", "data.grid.cell=2.0", "trainer=debug", "logger=none"]


def make_venv(root: Path) -> Path:
    """A venv that sees the test environment's packages (torch, latcoop, ...)."""
    venv.EnvBuilder(with_pip=True).create(root)
    site = next((root / "lib").glob("python3*/site-packages"))
    # addsitedir (not a bare path) so the test environment's editable latcoop install is active too.
    (site / "deps.pth").write_text(f"import site; site.addsitedir({sysconfig.get_paths()['purelib']!r})\n")
    python = root / "bin" / "python"
    # The venv's bundled setuptools may be too old to build; use the test environment's instead.
    subprocess.run([python, "-m", "pip", "uninstall", "-q", "-y", "setuptools"], check=True, capture_output=True)
    return python


def latcoop(python: Path, args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "LATCOOP_RUNS": str(cwd / "runs")}
    code = "import sys; from latcoop.cli.main import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.run([python, "-c", code, *args], capture_output=True, text=True, cwd=cwd, env=env)


@pytest.mark.parametrize("editable", [False, True], ids=["regular", "editable"])
def test_example_plugin_installs_lists_and_trains(editable, tmp_path):
    python = make_venv(tmp_path / "venv")
    install = [python, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation"]
    install += ["-e", str(EXAMPLE)] if editable else [str(EXAMPLE)]
    subprocess.run(install, check=True, capture_output=True, cwd=tmp_path)
    listed = latcoop(python, ["plugins"], tmp_path)
    assert listed.returncode == 0, listed.stderr
    assert "latcoop-plugin-example" in listed.stdout and "linear" in listed.stdout and "gated" in listed.stdout
    fit = latcoop(python, ["fit", "compensator=linear", *QUICK], tmp_path)
    assert fit.returncode == 0, fit.stderr[-3000:]
    if not editable:
        return
    # A multirun mixing a built-in and a plugin compensator, and the plugin's fuser.
    sweep = latcoop(python, ["fit", "-m", "compensator=none,linear", "fuser=gated", *QUICK], tmp_path)
    assert sweep.returncode == 0, sweep.stderr[-3000:]
    assert len(list((tmp_path / "runs" / "multirun").rglob("results.json"))) == 2
