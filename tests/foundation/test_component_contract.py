"""One contract for every component YAML: conf/<group>/*.yaml of each registry group and the
detector's conf/model/. Each YAML

* names a built-in component of its group (``name``; a file named after a component names that one,
  a preset variant such as encoder/bev_unet_paper.yaml may name another);
* states exactly that component's constructor arguments: none unknown, none missing, none that a
  builder injects itself (the channel's ``message_bytes``, the data module's channel and pose-error
  model, the detector's parts), ``*args``/``**kwargs`` not counted; values may be interpolations
  (``${encoder.channels}``), the keys count;
* composes and builds through the builder the CLI uses, into that component, which keeps the
  YAML's values (after interpolation) under the arguments' names where it keeps them at all.

And every built-in component has a YAML. The last test feeds the check broken YAMLs.
"""

from __future__ import annotations

import inspect
import re
from collections.abc import Callable
from typing import Any

import pytest
from helpers import compose_config
from omegaconf import DictConfig, OmegaConf

from latcoop.cli.main import conf_root
from latcoop.core import registry
from latcoop.core.presets import package
from latcoop.model.detector import CollaborativeDetector
from latcoop.run.build import build_channel, build_datamodule, build_model, plain

CONF = conf_root()
# group -> its config folder: every registry group, and the detector's own arguments
FOLDERS = {**{group: group for group in registry.GROUPS}, "model": "model"}
# Arguments a builder of latcoop.run.build passes itself, so that a YAML must not state them.
INJECTED = {
    "channel": {"message_bytes"},  # build_channel: the bytes per message follow from the model config
    "data": {"channel", "pose_error", "motion_flow", "forward_motion"},  # build_datamodule: from channel=, pose_error=, model=
    # build_model: the parts, root metric, run config, and the checkpoint loaders of init_from and teacher
    "model": {"encoder", "compensator", "fuser", "head", "metric", "config", "init_loader", "teacher_loader"},
}
YAMLS = [(group, path.stem) for group, folder in FOLDERS.items() for path in sorted((CONF / folder).glob("*.yaml"))]
IDS = [f"{FOLDERS[group]}/{stem}" for group, stem in YAMLS]
PLAIN = (bool, int, float, str, list, tuple)  # attribute types compared with the YAML's value


def yaml_node(folder: str, stem: str) -> DictConfig:
    """conf/<folder>/<stem>.yaml, unresolved, merged over its defaults list of the same folder
    (model/two_stage.yaml: ``[default, _self_]``) as Hydra composes it."""
    node = OmegaConf.load(CONF / folder / f"{stem}.yaml")
    if package(CONF / folder / f"{stem}.yaml") == "_global_":  # data/tiny.yaml also sets the root latency block
        node = node[folder]
    defaults = list(node.pop("defaults", None) or [])
    if not defaults:
        return node
    if "_self_" not in defaults:
        defaults.append("_self_")
    return OmegaConf.merge(*(node if d == "_self_" else yaml_node(folder, d) for d in defaults))


def builtins(group: str) -> set[str]:
    """The names latcoop itself registers in ``group`` (not a plugin's)."""
    return {name for name, entry in registry.REGISTRY.entries(group).items() if entry.package == "latcoop"}


def factory_of(group: str, name: Any) -> Callable:
    return CollaborativeDetector if group == "model" else registry.get(group, name)


def contract_problems(group: str, stem: str, node: DictConfig) -> list[str]:
    """What is wrong with ``node`` as conf/<folder>/<stem>.yaml of ``group`` (empty: nothing)."""
    problems = []
    keys = set(node)
    if group != "model":  # the detector's YAML has no name: it is always a CollaborativeDetector
        keys.discard("name")
        name = node.get("name")
        if name not in builtins(group):
            return [f"name={name!r} is no built-in {group}; those are {', '.join(sorted(builtins(group)))}"]
        if stem in builtins(group) and name != stem:
            problems.append(f"is named {stem}.yaml but builds {group} '{name}'")
    factory = factory_of(group, node.get("name"))
    target = factory.__init__ if inspect.isclass(factory) else factory
    params = {
        n for n, p in inspect.signature(target).parameters.items()
        if n != "self" and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
    }
    injected = INJECTED.get(group, set())
    expected = params - injected
    if stated := sorted(keys & injected):
        problems.append(f"states {stated}, which its builder passes itself (latcoop.run.build)")
    if unknown := sorted(keys - expected - injected):
        problems.append(f"states {unknown}, which {factory.__name__} does not take (it takes {sorted(expected)})")
    if missing := sorted(expected - keys):
        problems.append(f"misses {missing} of {factory.__name__}'s arguments")
    return problems


@pytest.mark.parametrize(("group", "stem"), YAMLS, ids=IDS)
def test_yaml_states_exactly_the_constructor_arguments(group, stem):
    problems = contract_problems(group, stem, yaml_node(FOLDERS[group], stem))
    assert not problems, f"conf/{FOLDERS[group]}/{stem}.yaml " + "; ".join(problems)


@pytest.mark.parametrize(("group", "stem"), YAMLS, ids=IDS)
def test_yaml_composes_and_builds_its_component(group, stem, tmp_path):
    folder = FOLDERS[group]
    overrides = [f"{folder}={stem}"]
    cfg = compose_config(overrides, tmp_path)  # interpolations resolve against the whole run config
    args = plain(cfg[folder])
    if group == "model":
        built = build_model(cfg)
    elif group == "channel":
        built = build_channel(cfg)
    elif group == "data":
        built = build_datamodule(cfg)
    else:
        built = registry.build(group, args)
    factory = factory_of(group, args.get("name"))
    if inspect.isclass(factory):
        assert isinstance(built, factory)
    kept = {key: getattr(built, key) for key in args if key != "name" and isinstance(getattr(built, key, None), PLAIN)}
    assert {k: list(v) if isinstance(v, tuple) else v for k, v in kept.items()} == {k: args[k] for k in kept}


@pytest.mark.parametrize("group", registry.GROUPS)
def test_every_builtin_component_has_a_yaml(group):
    named = {yaml_node(FOLDERS[group], stem).get("name") for g, stem in YAMLS if g == group}
    assert named == builtins(group), f"conf/{FOLDERS[group]}/ has no YAML for {sorted(builtins(group) - named)}"


def _set(key: str, value: Any) -> Callable[[DictConfig], None]:
    return lambda node: node.__setitem__(key, value)


def _drop(key: str) -> Callable[[DictConfig], None]:
    return lambda node: node.__delitem__(key)


BROKEN = [
    pytest.param("fuser", "v2vnet", _set("roundz", 3), r"states \['roundz'\], which V2VNetFuser does not take", id="unknown-key"),
    pytest.param("fuser", "v2vnet", _drop("rounds"), r"misses \['rounds'\]", id="missing-optional-argument"),
    pytest.param("encoder", "bev_unet_paper", _drop("in_channels"), r"misses \['in_channels'\]", id="missing-required-interpolated-argument"),
    # early takes *args/**kwargs, so building would swallow the key: only the contract sees it
    pytest.param("fuser", "early", _set("iou_threshold", 0.1), r"states \['iou_threshold'\]", id="key-swallowed-by-kwargs"),
    pytest.param("channel", "bandwidth", _set("message_bytes", 1000), r"states \['message_bytes'\], which its builder passes itself", id="injected-channel-argument"),
    pytest.param("data", "random", _set("channel", "ideal"), r"states \['channel'\], which its builder passes itself", id="injected-data-argument"),
    pytest.param("compensator", "ve", _set("name", "fase"), r"is named ve.yaml but builds compensator 'fase'", id="name-not-the-file"),
    pytest.param("head", "anchor", _set("name", "anchr"), r"name='anchr' is no built-in head", id="unknown-name"),
    pytest.param("pose_error", "none", _drop("name"), r"name=None is no built-in pose_error", id="no-name"),
    pytest.param("model", "default", _drop("lr"), r"misses \['lr'\] of CollaborativeDetector's arguments", id="model-missing-argument"),
    pytest.param("model", "two_stage", _set("name", "detector"), r"states \['name'\], which CollaborativeDetector does not take", id="model-with-a-name"),
]


@pytest.mark.parametrize(("group", "stem", "breakage", "message"), BROKEN)
def test_the_contract_catches_a_broken_yaml(group, stem, breakage, message):
    node = yaml_node(FOLDERS[group], stem)
    assert not contract_problems(group, stem, node)
    breakage(node)
    problems = "; ".join(contract_problems(group, stem, node))
    assert re.search(message, problems), problems
