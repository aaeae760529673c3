"""Composing configs in tests the way the CLI does."""

from __future__ import annotations

from pathlib import Path

from hydra import compose, initialize_config_module
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, open_dict

from latcoop.searchpath import register_search_path


def compose_config(overrides: list[str], output_dir: Path) -> DictConfig:
    """The composed run config with a Hydra runtime set, so ${hydra:...} resolves."""
    register_search_path()
    with initialize_config_module("latcoop.conf", version_base="1.3"):
        cfg = compose("config", overrides=overrides, return_hydra_config=True)
    with open_dict(cfg):
        cfg.hydra.runtime.output_dir = str(output_dir)
    HydraConfig.instance().set_config(cfg)
    with open_dict(cfg):
        del cfg["hydra"]
    return cfg
