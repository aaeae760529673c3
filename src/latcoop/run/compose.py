"""A run config from overrides, as ``latcoop fit`` composes it, for use from Python."""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Optional

from hydra import compose, initialize_config_module
from hydra.core.global_hydra import GlobalHydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, open_dict

from latcoop.core.searchpath import register_search_path


def compose_config(overrides: list[str] = (), run_dir: Optional[str | Path] = None) -> DictConfig:
    """The composed config of ``latcoop fit <overrides>`` (plugins' configs included), with
    ``run_dir`` (default: a new temporary folder) as the run folder that ``${hydra:...}`` keys read."""
    register_search_path()
    GlobalHydra.instance().clear()
    with initialize_config_module("latcoop.conf", version_base="1.3"):
        cfg = compose("config", overrides=list(overrides), return_hydra_config=True)
    with open_dict(cfg):
        cfg.hydra.runtime.output_dir = str(run_dir or tempfile.mkdtemp(prefix="latcoop-"))
    HydraConfig.instance().set_config(cfg)
    with open_dict(cfg):
        del cfg["hydra"]
    return cfg
