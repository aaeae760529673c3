"""Fixtures of the data tests: config presets as plain constructor arguments."""

from __future__ import annotations

from pathlib import Path

import pytest
from omegaconf import OmegaConf

from latcoop.core.presets import preset as load_preset

CONF = Path(__file__).resolve().parents[2] / "conf"


def _preset(name: str = "tiny", **overrides) -> dict:
    cfg = OmegaConf.to_container(load_preset("data", name), resolve=True)  # the root latency block resolved
    cfg.pop("name")
    cfg.update(overrides)
    return cfg


@pytest.fixture
def conf_dir() -> Path:
    """The repository's conf/ folder."""
    return CONF


@pytest.fixture
def preset():
    """``preset(name="tiny", **overrides)``: a data YAML as SyntheticDataModule keyword arguments."""
    return _preset
