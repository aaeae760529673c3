"""The config a checkpoint is evaluated with (`latcoop validate|test|predict ckpt_path=...`).

`latcoop fit` stores its command line's overrides in every checkpoint (StoreOverrides), beside the
resolved run config (the detector's hyper-parameters, kept for provenance). Evaluating composes the
stored overrides followed by this command line's, as Hydra composes one command line, under one
rule for every group: the new command line wins. A stored override is dropped when the new line
sets the same key, or chooses that key's group, by name (``fuser=max``) or through a preset it
names (``method=`` chooses a fuser and a compensator, ``experiment=`` the groups it overrides).
The parts that define the trained model and its world (STORED_KEYS) come from that composition;
the test-time conditions (channel, pose error, metric, trainer, callbacks, logger) come from this
command line alone, as in any run.
"""

from __future__ import annotations

import contextlib
import functools
import logging
from collections.abc import Iterator
from typing import Any

from hydra import compose, initialize_config_module
from hydra.core.global_hydra import GlobalHydra
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.override_parser.types import Override
from hydra.errors import HydraException
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf, open_dict
from omegaconf.errors import OmegaConfBaseException

from latcoop.core.searchpath import register_search_path
from latcoop.model.checkpoints import stored_config, stored_overrides

log = logging.getLogger("latcoop")

# Config keys that define the trained model and the world it was trained on.
STORED_KEYS = ("encoder", "compensator", "fuser", "head", "model", "data", "latency")
# Overrides that say which job runs and where it goes, not what it computes: never replayed.
PLACE_KEYS = ("task", "ckpt_path", "resume", "runs_dir")


def with_checkpoint_config(cfg: DictConfig, checkpoint: dict, ckpt_path: str, overrides: list[str]) -> DictConfig:
    """``cfg`` (this command line's config, from ``overrides``) with its STORED_KEYS recomposed from
    the checkpoint's fit command line followed by ``overrides``."""
    stored = stored_overrides(checkpoint)
    if stored is None:
        log.info("%s holds no fit command line (written before latcoop stored one): evaluating the config stored "
                 "in it, with the groups and keys this command line names.", ckpt_path)
        return named_over_stored(cfg, stored_config(checkpoint, ckpt_path), overrides)
    try:
        trained, alone = recompose(stored, overrides), composed_alone(tuple(stored))
    except (HydraException, OmegaConfBaseException) as err:
        log.warning("The fit command line stored in %s (%s) no longer composes (%s); evaluating the config stored in "
                    "it, with the groups and keys this command line names.", ckpt_path, " ".join(stored) or "no overrides",
                    str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__)
        return named_over_stored(cfg, stored_config(checkpoint, ckpt_path), overrides)
    changed = changed_keys(stored_config(checkpoint, ckpt_path), alone)
    if changed:  # a preset edited since training: its current values are evaluated
        log.warning("The presets changed since %s was trained: its command line now composes other values at %s%s "
                    "(the trained ones are in its stored config); name them on the command line to evaluate those.",
                    ckpt_path, ", ".join(changed[:3]), f" and {len(changed) - 3} more keys" if len(changed) > 3 else "")
    merged = cfg.copy()
    with open_dict(merged):
        for key in STORED_KEYS:
            if key in trained:
                merged[key] = trained[key]
    return merged


def recompose(stored: list[str], new: list[str]) -> DictConfig:
    """The config of the ``stored`` overrides followed by the ``new`` ones, less the stored ones
    the new line replaces (same key, or a group it chooses itself or through a preset)."""
    new = replayable(new)
    with _hydra():
        chosen = chosen_groups(new)
        named = {_identity(o) for o in _parse(new)}
        kept = [
            o.input_line for o in _parse(replayable(stored))
            if _identity(o) not in named and o.key_or_group.split(".")[0] not in chosen
        ]
        return compose("config", overrides=kept + new)


@functools.lru_cache(maxsize=8)
def composed_alone(stored: tuple[str, ...]) -> dict[str, Any]:
    """STORED_KEYS of the ``stored`` overrides composed today, resolved (once per checkpoint and
    process: a sweep evaluates one checkpoint many times)."""
    composed = recompose(list(stored), [])
    return {key: OmegaConf.to_container(composed[key], resolve=True) for key in STORED_KEYS if key in composed}


def replayable(overrides: list[str]) -> list[str]:
    """The overrides that say what a run computes (no Hydra settings, no job or place keys)."""
    kept = []
    for override in overrides:
        key = override.split("=", 1)[0].lstrip("+~")
        if not key.startswith("hydra") and key not in PLACE_KEYS:
            kept.append(override)
    return kept


def chosen_groups(overrides: list[str]) -> set[str]:
    """Config groups whose option ``overrides`` choose: named ones, and those that a preset they
    choose overrides in its defaults list (``override /fuser: disconet``), followed through presets."""
    loader = GlobalHydra.instance().config_loader()
    defaults = loader.compute_defaults_list("config", overrides, RunMode.RUN)
    return {key.split("@")[0] for key in defaults.overrides.override_choices}


def changed_keys(stored: dict[str, Any], composed: dict[str, Any]) -> list[str]:
    """Dotted keys of STORED_KEYS whose value in ``composed`` differs from ``stored``. A key only
    ``composed`` has is an option added since the checkpoint was trained, whose default keeps the
    behaviour it was trained with: not a change."""
    changed: list[str] = []

    def walk(ours: Any, theirs: Any, prefix: str) -> None:
        if isinstance(ours, dict) and isinstance(theirs, dict):
            for key in sorted(ours, key=str):
                walk(ours[key], theirs.get(key), f"{prefix}.{key}")
        elif ours != theirs:
            changed.append(prefix)

    for key in STORED_KEYS:
        if key in stored and key in composed:
            walk(stored[key], composed[key], key)
    return changed


def named_over_stored(cfg: DictConfig, stored: dict[str, Any], overrides: list[str]) -> DictConfig:
    """The evaluation config of a checkpoint without a stored command line: its stored config,
    except what the command line names (a group choice replaces the whole group, a key that key;
    method= also the fuser and compensator, experiment= everything)."""
    stored_cfg = OmegaConf.create(stored)
    named_groups, named_keys = set(), []
    for override in _parse(overrides):
        key = override.key_or_group.split("/")[0]
        if "." in key:
            named_keys.append(key)
        else:
            named_groups.add(key)
    if "method" in named_groups:  # a method preset chooses the fuser and the compensator
        named_groups |= {"fuser", "compensator"}
    if "experiment" in named_groups:  # an experiment may set anything: use the composed config
        named_groups |= set(STORED_KEYS)
    merged = cfg.copy()
    with open_dict(merged):
        for key in STORED_KEYS:
            if key in named_groups or key not in stored_cfg:
                continue
            merged[key] = stored_cfg[key]
        for key in named_keys:
            if key.split(".")[0] in STORED_KEYS and key.split(".")[0] not in named_groups:
                OmegaConf.update(merged, key, OmegaConf.select(cfg, key), force_add=True)
    return merged


def _parse(overrides: list[str]) -> list[Override]:
    return OverridesParser.create().parse_overrides(overrides)


def _identity(override: Override) -> tuple[str, Any]:
    return override.key_or_group, override.package


@contextlib.contextmanager
def _hydra() -> Iterator[None]:
    """Inside a Hydra job its own config search path; elsewhere (tests, tools) latcoop's."""
    if GlobalHydra.instance().is_initialized():
        yield
        return
    register_search_path()
    with initialize_config_module("latcoop.conf", version_base="1.3"):
        yield
