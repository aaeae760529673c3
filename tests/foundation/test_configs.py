"""Every option of the config groups that hold no component (trainer, callbacks, logger) composes and
instantiates as it says, swept from the group folders. The component groups and model/ (each YAML
against its constructor, composed and built): test_component_contract.py; the method= and
experiment= presets (composed and built): test_presets.py."""

from __future__ import annotations

import lightning as L
import pytest
import torch
from helpers import compose_config
from hydra.utils import get_class

from latcoop.cli.main import config_groups
from latcoop.core.registry import check_arguments
from latcoop.run.build import _instantiate_all, build_trainer, plain

ELSEWHERE = {"encoder", "compensator", "fuser", "head", "channel", "pose_error", "data", "model", "method", "experiment"}
OPTIONS = [(group, option) for group, options in sorted(config_groups().items()) if group not in ELSEWHERE for option in options]


def test_every_group_has_options():
    groups = config_groups()
    for group in ("encoder", "compensator", "fuser", "head", "data", "channel", "trainer", "callbacks", "logger", "model"):
        assert groups.get(group), f"config group {group} has no options"


@pytest.mark.parametrize(("group", "option"), OPTIONS, ids=[f"{g}={o}" for g, o in OPTIONS])
def test_option_composes_and_instantiates(group, option, tmp_path):
    cfg = compose_config([f"{group}={option}"], tmp_path)
    if group == "trainer":
        args = plain(cfg.trainer)
        args.pop("_target_")
        check_arguments(L.Trainer, args, where="trainer")
        needs_gpu = args.get("accelerator") in ("gpu", "cuda") or (args.get("devices", 1) not in (1, "1", "auto") and args.get("accelerator") != "cpu")
        if not needs_gpu or torch.cuda.is_available():
            trainer = build_trainer(cfg)
            assert trainer.fast_dev_run == args["fast_dev_run"]
            assert trainer.max_epochs == (1 if args["fast_dev_run"] else args["max_epochs"])  # one batch of each
            assert trainer.gradient_clip_val == args["gradient_clip_val"]
            if isinstance(args.get("devices"), int):
                assert trainer.num_devices == args["devices"]
    elif group in ("callbacks", "logger"):
        entries = [node for node in (cfg[group] or {}).values() if node is not None]
        built = _instantiate_all(group, cfg[group])
        assert len(built) == len(entries)
        for obj, node in zip(built, entries, strict=True):
            assert isinstance(obj, get_class(node._target_))
    else:
        pytest.fail(f"config group {group} has no check: add one here or in test_component_contract.py")
