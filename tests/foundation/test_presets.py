"""Every method= and experiment= preset (conf/method/, conf/experiment/) builds, not only composes:
its model and data module are built with the parts the preset chooses and the values it sets, and
every run an experiment sweeps (hydra.sweeper.params) builds too. Method presets, which leave the
data alone, also run a batch of random data (training losses, then detections)."""

from __future__ import annotations

import itertools
from typing import Any

import pytest
import torch
import yaml
from helpers import compose_config
from omegaconf import DictConfig, OmegaConf

from latcoop.cli.main import conf_root
from latcoop.core import registry
from latcoop.run.build import build_datamodule, build_model

CONF = conf_root()
PARTS = ("encoder", "compensator", "fuser", "head")
PLAIN = (bool, int, float, str, list, tuple)  # attribute types compared with the preset's value
METHODS = sorted(p.stem for p in (CONF / "method").glob("*.yaml"))
EXPERIMENTS = sorted(p.stem for p in (CONF / "experiment").glob("*.yaml"))
# Small random batches with latency, so that every compensator rolls its history forward (tau = 2).
RANDOM = ["data=random", "data.grid.cell=2.0", "data.batch_size=2", "channel=fixed", "channel.tau=2"]


def preset(folder: str, stem: str) -> DictConfig:
    return OmegaConf.load(CONF / folder / f"{stem}.yaml")


def choices(folder: str, stem: str) -> dict[str, str]:
    """group -> option that a preset's defaults list chooses (``override /fuser: disconet``), a
    method chosen by an experiment followed into its own choices."""
    chosen: dict[str, str] = {}
    for entry in preset(folder, stem).get("defaults") or []:
        if not isinstance(entry, DictConfig):
            continue
        for key, option in entry.items():
            group = str(key).removeprefix("override ").strip().lstrip("/")
            chosen[group] = option
            if group == "method":
                chosen.update(choices("method", option))
    return chosen


def sweep_points(experiment: str) -> list[list[str]]:
    """The overrides of each run ``latcoop fit -m experiment=<experiment>`` starts."""
    params = OmegaConf.select(preset("experiment", experiment), "hydra.sweeper.params") or {}
    keys = list(params)
    if not keys:  # a single run: test_experiment_preset_builds_its_model_and_data
        return []
    values = [str(params[k]).split(",") for k in keys]
    return [[f"{k}={v.strip()}" for k, v in zip(keys, point, strict=True)] for point in itertools.product(*values)]


SWEEPS = [(e, point) for e in EXPERIMENTS for point in sweep_points(e)]


def assert_keeps(obj: Any, values: dict, where: str) -> None:
    """Values the preset sets that ``obj`` keeps under the same name are the preset's."""
    for key, value in values.items():
        kept = getattr(obj, key, None)
        if isinstance(kept, PLAIN) and not isinstance(value, dict):
            assert (list(kept) if isinstance(kept, tuple) else kept) == value, f"{where}.{key}"


def assert_follows(model, datamodule, cfg: DictConfig, chosen: dict[str, str], values: dict) -> None:
    """The built model and data module hold what the presets chose and set."""
    for group, option in chosen.items():
        if group in PARTS:
            name = preset(group, option).name
            assert isinstance(getattr(model, group), registry.get(group, name)), f"{group}={option}"
        elif group == "data":
            assert isinstance(datamodule, registry.get("data", preset("data", option).name)), f"data={option}"
        elif group == "channel":
            assert isinstance(datamodule.channel, registry.get("channel", preset("channel", option).name)), f"channel={option}"
    for group in PARTS:
        assert_keeps(getattr(model, group), OmegaConf.to_container(cfg[group], resolve=True) | values.get(group, {}), group)
    assert_keeps(datamodule, values.get("data", {}), "data")
    # a two-stage preset (model=two_stage) freezes the parts it names: only the rest trains
    assert model.frozen == list(cfg.model.freeze)
    for part in PARTS:
        trainable = any(p.requires_grad for p in getattr(model, part).parameters())
        assert not (trainable and part in model.frozen), f"{part} is frozen but trains"
    # the recurrent compensators' shape follows the preset (Table 1 rows: scales, time modulation)
    compensator = model.compensator
    if hasattr(compensator, "cell_feature"):
        assert len(compensator.cell_feature.gates.convs) == cfg.compensator.scales
        assert (compensator.modulate_feature is not None) == cfg.compensator.time_modulation


def dotted(overrides: list[str]) -> dict:
    """``data.history=2`` -> {"data": {"history": 2}} (values read as YAML, as Hydra reads them)."""
    nested: dict = {}
    for override in overrides:
        key, _, value = override.partition("=")
        if "." in key:
            group, _, rest = key.partition(".")
            nested.setdefault(group, {})[rest] = yaml.safe_load(value)
    return nested


@pytest.mark.parametrize("method", METHODS)
def test_method_preset_builds_and_runs_a_batch(method, tmp_path):
    cfg = compose_config([f"method={method}", *RANDOM], tmp_path)
    model, datamodule = build_model(cfg), build_datamodule(cfg)
    values = OmegaConf.to_container(preset("method", method), resolve=False)
    values.pop("defaults", None)
    assert_follows(model, datamodule, cfg, choices("method", method), values)
    batch = next(iter(datamodule.train_dataloader()))
    losses = model._losses(batch, model(batch))
    assert torch.isfinite(losses["loss"]), method
    model.eval()
    with torch.no_grad():
        detections = model.detect(batch)
    assert detections.boxes.shape[0] == batch.batch_size and detections.boxes.shape[-1] == 5


# Experiments choose their data (the default synthetic world, whose scenes take minutes to generate on
# the CPU; V2X-Sim, which must be on disk) and set data keys that data=random does not take (e.g.
# data.scenes), so no batch runs here: model and data module are built (the data lazily, nothing is
# generated or read). trainer=gpu (paper_v2xsim) is left to test_configs.py, which builds trainers.
@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_experiment_preset_builds_its_model_and_data(experiment, tmp_path):
    # a two-stage recipe (bev_flow) needs model.init_from=<its DiscoNet>; without one the composed
    # config has none and the model is built fresh (frozen parts and all)
    cfg = compose_config([f"experiment={experiment}"], tmp_path)
    values = OmegaConf.to_container(preset("experiment", experiment), resolve=False)
    for key in ("defaults", "hydra"):
        values.pop(key, None)
    assert_follows(build_model(cfg), build_datamodule(cfg), cfg, choices("experiment", experiment), values)


# Slow (17 runs, ~9 s at 1 thread): most of them differ from a method preset built above only by the
# experiment's callbacks and trainer, which do not change the model; `make test-slow` runs them.
@pytest.mark.slow
@pytest.mark.parametrize(("experiment", "point"), SWEEPS, ids=[f"{e}:{','.join(p)}" for e, p in SWEEPS])
def test_every_run_an_experiment_sweeps_builds(experiment, point, tmp_path):
    cfg = compose_config([f"experiment={experiment}", *point], tmp_path)
    chosen = choices("experiment", experiment)
    for override in point:
        key, _, option = override.partition("=")
        if key == "method":
            chosen.update(choices("method", option))
    assert_follows(build_model(cfg), build_datamodule(cfg), cfg, chosen, dotted(point))
