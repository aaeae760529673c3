"""One validation pass over a composed config, for commands that build nothing (``latcoop config``):
the checks ``fit`` and ``test`` make while building, made without building."""

from __future__ import annotations

from omegaconf import DictConfig

from latcoop.core import registry
from latcoop.model.detector import CollaborativeDetector
from latcoop.run.build import plain
from latcoop.run.fit_config import check_learning_rate, check_root_keys

# the groups whose node names a registered component (the data module too)
GROUPS = ("encoder", "compensator", "fuser", "head", "channel", "pose_error", "data")


def validate_config(cfg: DictConfig) -> None:
    """ConfigError (one line) for a root switch, a group's argument or a model key that no run
    could use: unknown keys, wrong types, nan, and the root and learning-rate rules."""
    check_root_keys(cfg)
    for group in GROUPS:
        node = cfg.get(group)
        if node is None:
            continue
        args = plain(node)
        factory = registry.get(group, args.pop("name"))
        registry.check_arguments(factory, args, where=f"{group} '{node.name}'", prefix=group, complete=False)
    registry.check_arguments(CollaborativeDetector, plain(cfg.model), where="model", prefix="model", complete=False)
    check_learning_rate(cfg)
