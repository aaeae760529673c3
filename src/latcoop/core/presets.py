"""A config preset read on its own, outside a composed run config (tools and tests that build one
component straight from its YAML).

Presets interpolate the root config's ``latency`` block (``max_tau: ${latency.max_tau}``), and a
preset that changes that block (``data/tiny.yaml``) is written in Hydra's global package. ``preset``
returns the group's node as a composed run config would hold it, inside a root that has the
latency block (as the preset sets it), so those interpolations resolve.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Optional

from omegaconf import DictConfig, OmegaConf

from latcoop.core.searchpath import conf_root


def package(path: Path) -> Optional[str]:
    """The ``# @package`` of a YAML file's header (None: the group's own package)."""
    for line in path.read_text().splitlines():
        if not line.startswith("#"):
            break
        key, _, value = line.lstrip("#").strip().partition(" ")
        if key == "@package":
            return value.strip()
    return None


def preset(group: str, name_or_path: str | Path, **root: Any) -> DictConfig:
    """``conf/<group>/<name>.yaml`` (or a YAML path) as the node a run config holds under ``group``;
    ``root`` adds other top-level nodes its interpolations read (e.g. ``encoder={"channels": 8}``)."""
    path = Path(name_or_path)
    if not path.suffix:
        path = conf_root() / group / f"{name_or_path}.yaml"
    node = load_with_defaults(path)
    latency = OmegaConf.load(conf_root() / "config.yaml").latency
    if package(path) == "_global_":  # the group's node plus root keys (its latency)
        latency = OmegaConf.merge(latency, node.get("latency") or {})
        node = node[group]
    tree = OmegaConf.create({**root, "latency": latency, group: node})
    return tree[group]


def load_with_defaults(path: Path) -> DictConfig:
    """A group's YAML merged over the YAMLs of the same group its defaults list names (``fase``
    builds on ``ve``, ``syncnet`` on ``fase``), as Hydra composes them; ``_self_`` last unless placed."""
    node = OmegaConf.load(path)
    defaults = [d for d in (node.pop("defaults", None) or []) if isinstance(d, str)]  # override /group entries are a preset's own
    if not defaults:
        return node
    if "_self_" not in defaults:
        defaults.append("_self_")
    return OmegaConf.merge(*(node if d == "_self_" else load_with_defaults(path.parent / f"{d}.yaml") for d in defaults))
