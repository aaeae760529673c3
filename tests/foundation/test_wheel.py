"""A wheel built from the repo works in a fresh venv, from a folder outside the source tree."""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_wheel_installs_and_runs_outside_the_repo(tmp_path):
    dist = tmp_path / "dist"
    subprocess.run([sys.executable, "-m", "build", "--wheel", "--no-isolation", "--outdir", str(dist), str(REPO)],
                   check=True, capture_output=True, cwd=tmp_path)
    (wheel,) = dist.glob("latcoop-*.whl")
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=False).create(env_dir)
    site = next((env_dir / "lib").glob("python3*/site-packages"))
    # Dependencies (torch, lightning, ...) come from the test environment; latcoop only from the wheel.
    (site / "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--target", str(site), str(wheel)],
                   check=True, capture_output=True)
    python = env_dir / "bin" / "python"
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {**os.environ, "LATCOOP_RUNS": str(work / "runs")}
    where = subprocess.run([python, "-c", "import latcoop, latcoop.conf; print(latcoop.__file__, latcoop.conf.__file__)"],
                           check=True, capture_output=True, text=True, cwd=work, env=env).stdout
    assert str(REPO) not in where, f"latcoop was imported from the source tree: {where}"
    cli = [python, "-c", "import sys; from latcoop.cli.main import main; sys.exit(main())"]
    plugins = subprocess.run([*cli, "plugins"], capture_output=True, text=True, cwd=work, env=env)
    assert plugins.returncode == 0, plugins.stderr
    assert "disconet" in plugins.stdout
    fit = subprocess.run([*cli, "fit", "data=random", "data.grid.cell=2.0", "trainer.fast_dev_run=true", "logger=none"],
                         capture_output=True, text=True, cwd=work, env=env)
    assert fit.returncode == 0, fit.stdout[-3000:] + fit.stderr[-3000:]
    assert list((work / "runs").rglob("results.json"))
