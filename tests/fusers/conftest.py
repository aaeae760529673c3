"""Fixtures for the fuser tests: build fusers from their shipped YAML, make small inputs."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf

from latcoop.core import registry

CONF = Path(__file__).resolve().parents[2] / "conf" / "fuser"


def build_from_yaml(name: str, channels: int = 8, **overrides):
    """Build ``conf/fuser/<name>.yaml`` through the registry, as the CLI would."""
    cfg = OmegaConf.create(
        {"encoder": {"channels": channels}, "fuser": OmegaConf.load(CONF / f"{name}.yaml")}
    )
    fuser_cfg = OmegaConf.to_container(cfg.fuser, resolve=True)
    fuser_cfg.update(overrides)
    if name == "disconet":
        fuser_cfg["hidden"] = [16, 8, 4]  # keep the tests tiny; the YAML holds the paper widths
    return registry.build("fuser", fuser_cfg)


@pytest.fixture
def build_fuser():
    return build_from_yaml


def _make_inputs(b: int = 3, j: int = 4, c: int = 8, h: int = 5, w: int = 6, seed: int = 0):
    """Random ego [B, C, h, w], neighbours [B, J, C, h, w] and a mask with mixed presence."""
    gen = torch.Generator().manual_seed(seed)
    ego = torch.randn(b, c, h, w, generator=gen)
    neighbours = torch.randn(b, j, c, h, w, generator=gen)
    mask = torch.rand(b, j, generator=gen) > 0.4
    mask[0, 0] = True  # at least one link present
    if b > 1:
        mask[1] = False  # one ego alone
    return ego, neighbours, mask


@pytest.fixture
def make_inputs():
    return _make_inputs
