"""Shared fixtures: every test gets its own run folder root and scene cache. Also puts
tests/foundation on the import path, so every test folder can ``from helpers import ...``
(compose_config, box_polygon)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent / "foundation"))

# Two cores shared by the whole suite: one thread per test process keeps timings predictable.
torch.set_num_threads(1)


@pytest.fixture(autouse=True)
def isolated_runs(tmp_path, monkeypatch):
    """Run folders under the test's tmp_path; the scene cache shared within the session."""
    monkeypatch.setenv("LATCOOP_RUNS", str(tmp_path / "runs"))
    return tmp_path / "runs"


@pytest.fixture(scope="session", autouse=True)
def shared_cache(tmp_path_factory):
    """One scene cache for the test session, so the tiny world is generated once."""
    import os

    path = os.environ.get("LATCOOP_CACHE") or str(tmp_path_factory.mktemp("cache"))
    os.environ["LATCOOP_CACHE"] = path
    return path
