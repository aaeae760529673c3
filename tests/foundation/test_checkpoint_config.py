"""Evaluating a checkpoint recomposes the fit command line stored in it followed by the new one:
`latcoop test ckpt_path=... <group>=<option>` changes exactly what it names, for every group
(method= and experiment= included); old checkpoints without a stored command line still work."""

from __future__ import annotations

import copy
import logging

import pytest
import torch
from hydra import compose, initialize_config_module
from hydra.core.global_hydra import GlobalHydra
from omegaconf import DictConfig, OmegaConf

from latcoop.cli.main import config_groups, main
from latcoop.core.searchpath import register_search_path
from latcoop.model.checkpoints import OVERRIDES_KEY
from latcoop.run.build import stored_part
from latcoop.run.checkpoint_config import STORED_KEYS, with_checkpoint_config

# The fit command line of the checkpoint: something in every part a test command may name.
TRAINED = [
    "data=random", "data.grid.cell=2.0", "fuser=mean", "compensator=ve", "compensator.hidden=4",
    "encoder.channels=16", "head.score_threshold=0.3", "model.lr=0.01", "latency.max_tau=8",
    "channel=exponential", "pose_error=gaussian", "trainer.max_epochs=3", "seed=7",
]
# The option each group is evaluated with (any other group: its first option).
OPTIONS = {
    "callbacks": "curriculum", "channel": "bandwidth", "compensator": "syncnet", "data": "tiny",
    "encoder": "bev_unet_paper", "experiment": "demo", "fuser": "max", "logger": "csv",
    "method": "disconet_syncnet", "model": "two_stage", "pose_error": "drift", "trainer": "cpu",
}
# The groups an option chooses: the preset's own `override /<group>` entries, followed through presets.
CHOOSES = {
    "method=disconet_syncnet": {"method", "fuser", "compensator"},
    "experiment=demo": {"experiment", "data", "method", "fuser", "compensator", "channel"},
}
PLACE = ["task=test", "ckpt_path=trained.ckpt", "hydra.run.dir=/tmp/evaluation"]


# What else must hold after each command line (dotted key -> value), beyond the recomposition.
FACTS = {
    "": {"fuser.name": "mean", "compensator.max_tau": 8, "latency.max_tau": 8, "channel.name": "ideal", "pose_error.name": "none"},
    "fuser=max": {"fuser.name": "max", "compensator.name": "ve", "compensator.hidden": 4},
    "method=disconet_syncnet": {"fuser.name": "disconet", "compensator.name": "syncnet", "compensator.hidden": 8,
                                "data.grid.cell": 2.0, "encoder.channels": 16, "model.lr": 0.01},
    "experiment=demo": {"data.name": "synthetic", "data.scenes.train": 10, "fuser.name": "disconet",
                        "compensator.name": "none", "encoder.channels": 16, "encoder.stride": 8},
    "channel=bandwidth": {"channel.max_tau": 8},  # a test-time channel clips at the trained horizon
}


def composed(overrides: list[str]) -> DictConfig:
    """The run config of a command line (no Hydra node: what is compared holds no ${hydra:...})."""
    register_search_path()
    if GlobalHydra.instance().is_initialized():
        return compose("config", overrides=overrides)
    with initialize_config_module("latcoop.conf", version_base="1.3"):
        return compose("config", overrides=overrides)


def checkpoint(overrides: list[str], tmp_path, stored: bool = True) -> dict:
    """What `latcoop fit <overrides>` saves, without the weights."""
    config = stored_part(composed(overrides))
    ckpt = {"state_dict": {}, "hyper_parameters": {"config": config}}
    if stored:
        ckpt[OVERRIDES_KEY] = [*overrides, "task=fit", f"hydra.run.dir={tmp_path / 'trained'}"]
    return ckpt


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> dict:
    return checkpoint(TRAINED, tmp_path_factory.mktemp("trained"))


@pytest.fixture
def hydra_context():
    """One Hydra context for a test's compositions (the CLI's job has its own)."""
    register_search_path()
    with initialize_config_module("latcoop.conf", version_base="1.3"):
        yield


def evaluate(ckpt: dict, new: list[str]):
    """(the config `latcoop test ckpt_path=... <new>` evaluates, the new command line's own)."""
    cfg = composed([*new, "task=test"])
    return with_checkpoint_config(cfg, ckpt, "trained.ckpt", [*new, *PLACE]), cfg


def resolved(cfg, key: str):
    return OmegaConf.to_container(cfg[key], resolve=True)  # STORED_KEYS: dict nodes


def unresolved(cfg, key: str):
    return OmegaConf.to_container(cfg, resolve=False)[key]


NAMED = {g: f"{g}={OPTIONS.get(g, options[0])}" for g, options in sorted(config_groups().items()) if g != "hydra"}
# Each group that shapes the trained model on its own; the test-time groups (all others) together.
TEST_TIME = [o for g, o in NAMED.items() if g not in (*STORED_KEYS, "method", "experiment")]
CASES = [[], *([o] for o in NAMED.values() if o not in TEST_TIME), TEST_TIME]


@pytest.mark.parametrize("new", CASES, ids=[" ".join(c) or "nothing" for c in CASES])
def test_a_named_group_changes_exactly_what_it_names(new, trained, hydra_context):
    evaluated, cfg = evaluate(trained, new)
    chosen = set().union(*(CHOOSES.get(o, {o.split("=")[0]}) for o in new))
    kept = [o for o in TRAINED if o.split("=")[0].split(".")[0] not in chosen]
    expected = composed([*kept, *new])  # the stored command line, then the new one
    for key in STORED_KEYS:  # the trained model and world, as the two command lines compose them
        assert resolved(evaluated, key) == resolved(expected, key), key
    for key in set(cfg) - set(STORED_KEYS):  # test-time conditions: the new command line's
        assert unresolved(evaluated, key) == unresolved(cfg, key), key
    for key, value in [fact for o in new or [""] for fact in FACTS.get(o, {}).items()]:
        assert OmegaConf.select(evaluated, key) == value, key


def test_a_checkpoint_without_a_command_line_uses_its_stored_config(tmp_path, hydra_context, caplog):
    ckpt = checkpoint(TRAINED, tmp_path, stored=False)  # written before latcoop stored the command line
    with caplog.at_level(logging.INFO, logger="latcoop"):
        evaluated, _ = evaluate(ckpt, ["fuser=max"])
    assert [r.message for r in caplog.records if "holds no fit command line" in r.message]
    assert (evaluated.fuser.name, evaluated.compensator.name, evaluated.data.grid.cell) == ("max", "ve", 2.0)
    method, _ = evaluate(ckpt, ["method=disconet_syncnet"])
    assert (method.fuser.name, method.compensator.name) == ("disconet", "syncnet")


def test_a_stored_command_line_that_no_longer_composes_falls_back(trained, hydra_context, caplog):
    ckpt = {**trained, OVERRIDES_KEY: [*trained[OVERRIDES_KEY], "fuser=renamed_since"]}
    with caplog.at_level(logging.WARNING, logger="latcoop"):
        evaluated, _ = evaluate(ckpt, [])
    (line,) = [r.message for r in caplog.records if "no longer composes" in r.message]
    assert "fuser=renamed_since" in line and evaluated.fuser.name == "mean"


def test_a_preset_changed_since_training_is_named(trained, hydra_context, caplog):
    ckpt = copy.deepcopy(trained)
    ckpt["hyper_parameters"]["config"]["data"]["grid"]["cell"] = 4.0  # what data=random held back then
    with caplog.at_level(logging.WARNING, logger="latcoop"):
        evaluate(ckpt, [])
    (line,) = [r.message for r in caplog.records if "presets changed" in r.message]
    assert "data.grid.cell" in line


def test_fit_stores_its_command_line_and_test_replays_it(tmp_path):
    fit = ["data=random", "data.grid.cell=2.0", "fuser=mean", "trainer=debug", "logger=none"]
    assert main(["fit", *fit, f"hydra.run.dir={tmp_path / 'trained'}"]) == 0
    ckpt = tmp_path / "trained" / "checkpoints" / "last.ckpt"
    stored = torch.load(ckpt, map_location="cpu", weights_only=True)
    assert stored[OVERRIDES_KEY][: len(fit)] == fit and stored["hyper_parameters"]["config"]["fuser"]["name"] == "mean"
    test = ["test", f"ckpt_path={ckpt}", "data.batch_size=1", "logger=none", "trainer.limit_test_batches=1"]
    assert main([*test, f"hydra.run.dir={tmp_path / 'tested'}"]) == 0
    ran = OmegaConf.load(tmp_path / "tested" / "config.yaml")
    assert (ran.fuser.name, ran.data.grid.cell, ran.data.batch_size, ran.task) == ("mean", 2.0, 1, "test")
