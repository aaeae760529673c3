"""Every option of every config group composes and instantiates (swept from the group folders)."""

from __future__ import annotations

import lightning as L
import pytest
import torch
from helpers import compose_config

from latcoop import registry
from latcoop.build import _instantiate_all, build_channel, build_datamodule, build_model, build_trainer, plain
from latcoop.cli import config_groups
from latcoop.registry import check_arguments

COMPONENTS = ("encoder", "compensator", "fuser", "head", "channel", "pose_error")
OPTIONS = [(group, option) for group, options in sorted(config_groups().items()) for option in options]


def test_every_group_has_options():
    groups = config_groups()
    for group in ("encoder", "compensator", "fuser", "head", "data", "channel", "trainer", "callbacks", "logger", "model"):
        assert groups.get(group), f"config group {group} has no options"


@pytest.mark.parametrize(("group", "option"), OPTIONS, ids=[f"{g}={o}" for g, o in OPTIONS])
def test_option_composes_and_instantiates(group, option, tmp_path):
    overrides = [f"{group}={option}"]
    if group == "model" and option == "two_stage":
        overrides.append("model.init_from=null")
    cfg = compose_config(overrides, tmp_path)
    if group in COMPONENTS:
        # a channel may take the bytes per message of the model (bandwidth), which build_channel injects
        component = build_channel(cfg) if group == "channel" else registry.build(group, plain(cfg[group]))
        assert component is not None
        # keys equal constructor arguments: building would have failed on any extra or missing key
    elif group == "data":
        assert build_datamodule(cfg) is not None
    elif group == "trainer":
        args = plain(cfg.trainer)
        args.pop("_target_")
        check_arguments(L.Trainer, args, where="trainer")
        needs_gpu = args.get("accelerator") in ("gpu", "cuda") or (args.get("devices", 1) not in (1, "1", "auto") and args.get("accelerator") != "cpu")
        if not needs_gpu or torch.cuda.is_available():
            assert build_trainer(cfg) is not None
    elif group in ("callbacks", "logger"):
        _instantiate_all(group, cfg[group])
    elif group in ("model", "experiment"):
        assert build_model(cfg) is not None
        assert build_datamodule(cfg) is not None
