"""Every fuser YAML: keys are exactly the constructor's arguments, and it builds via the registry."""

from __future__ import annotations

import inspect
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from latcoop import registry

CONF = Path(__file__).resolve().parents[2] / "conf" / "fuser"

ALL = sorted(p.stem for p in CONF.glob("*.yaml"))


def test_every_registered_fuser_has_a_yaml():
    assert set(registry.names("fuser")) >= {
        "single",
        "early",
        "late",
        "disconet",
        "v2vnet",
        "attention",
        "max",
        "mean",
        "sum",
        "cat",
    }
    assert {registry.REGISTRY.entries("fuser")[n].package for n in ALL} == {"latcoop"}
    assert set(ALL) == {
        n for n in registry.names("fuser") if registry.REGISTRY.entries("fuser")[n].package == "latcoop"
    }


@pytest.mark.parametrize("name", ALL)
def test_yaml_keys_match_and_build(name, build_fuser):
    raw = OmegaConf.load(CONF / f"{name}.yaml")
    assert raw.name == name
    params = set(inspect.signature(registry.get("fuser", name).__init__).parameters) - {
        "self",
        "args",
        "kwargs",
    }
    assert set(raw) - {"name"} == params
    fuser = build_fuser(name)
    assert fuser.stage in {"input", "feature", "output"}
    assert isinstance(fuser.has_attention, bool)
