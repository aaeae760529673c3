"""The house in layers: import-linter's contracts (pyproject.toml, [tool.importlinter]) hold on
today's package, and an import from a lower layer to a higher one breaks them."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import latcoop

PACKAGE = Path(latcoop.__file__).parent
REPO = PACKAGE.parents[1]
PYPROJECT = REPO / "pyproject.toml"
pytestmark = pytest.mark.skipif(not PYPROJECT.is_file(), reason="needs the source checkout's pyproject.toml")


def lint(root: Path) -> subprocess.CompletedProcess:
    """import-linter on the package under ``root``/src with the project's contracts."""
    code = "import sys; from importlinter.cli import lint_imports; sys.exit(lint_imports(no_cache=True))"
    env = {"PYTHONPATH": str(root / "src"), "PATH": ""}
    return subprocess.run([sys.executable, "-c", code], cwd=root, env=env, capture_output=True, text=True)


def copy_of_package(tmp_path: Path) -> Path:
    shutil.copytree(PACKAGE, tmp_path / "src" / "latcoop", ignore=shutil.ignore_patterns("__pycache__", "conf"))
    shutil.copy(PYPROJECT, tmp_path / "pyproject.toml")
    return tmp_path


def test_only_the_public_api_at_the_root():
    assert sorted(p.name for p in PACKAGE.glob("*.py")) == ["__init__.py"]


def test_every_layer_says_what_it_owns():
    missing = [p.parent.name for p in PACKAGE.glob("*/__init__.py") if len(ast.get_docstring(ast.parse(p.read_text())) or "") < 80]
    assert not missing, f"subpackages without a docstring saying what they own: {missing}"


def test_the_contracts_hold(tmp_path):
    result = lint(copy_of_package(tmp_path))
    assert result.returncode == 0, result.stdout + result.stderr
    assert "2 kept, 0 broken" in result.stdout


@pytest.mark.parametrize(
    ("module", "wrong", "contract"),
    [
        ("model/detector.py", "import latcoop.reporting.report", "Layers"),
        ("core/errors.py", "import latcoop.cli.main", "Layers"),
        ("components/fusers/mean.py", "import latcoop.components.heads.anchor", "Component kinds"),
    ],
)
def test_a_wrong_way_import_breaks_them(tmp_path, module, wrong, contract):
    root = copy_of_package(tmp_path)
    target = root / "src" / "latcoop" / module
    target.write_text(target.read_text() + f"\n{wrong}  # the wrong way\n")
    result = lint(root)
    assert result.returncode == 1, result.stdout + result.stderr
    assert f"{contract}" in result.stdout and "BROKEN" in result.stdout
