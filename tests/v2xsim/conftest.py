"""A V2X-Sim fixture on disk, written once per test session (tests/v2xsim/v2xsim_fixture.py)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))  # the fixture writer is a plain helper module here

from v2xsim_fixture import Fixture, write_v2xsim  # noqa: E402


@pytest.fixture(scope="session")
def v2xsim(tmp_path_factory) -> Fixture:
    return write_v2xsim(tmp_path_factory.mktemp("v2xsim") / "V2X-Sim-det")
