"""Third-party plugin discovery through Python entry points, read without importing plugin code.

A plugin package declares, in its pyproject.toml::

    [project.entry-points."latcoop.components"]
    "compensator.myflow" = "latcoop_myflow.compensator:MyFlow"     # group.name = module:attr

    [project.entry-points."latcoop.configs"]
    latcoop_myflow = "latcoop_myflow.conf"                          # a package holding <group>/<name>.yaml

``group`` is a registry group (``latcoop.core.registry.GROUPS``), named like its config group
(``data.mydata`` for ``data=mydata``); the old ``dataset.<name>`` still registers under ``data``,
with a warning. Entry points are metadata: listing them imports nothing. A component's module is
imported only when it is built. Set ``LATCOOP_NO_PLUGINS=1`` to ignore every plugin.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass
from importlib import metadata

from latcoop.core.errors import ConfigError
from latcoop.core.registry import GROUPS, Registry

COMPONENTS_GROUP = "latcoop.components"
CONFIGS_GROUP = "latcoop.configs"
DISABLE_ENV = "LATCOOP_NO_PLUGINS"
# Entry-point group prefixes renamed since (old -> new): still registered, with a one-line warning.
RENAMED_GROUPS = {"dataset": "data"}


@dataclass
class PluginProblem:
    """A plugin entry that could not be registered, and why."""

    package: str
    entry: str
    reason: str


problems: list[PluginProblem] = []


def plugins_enabled() -> bool:
    return os.environ.get(DISABLE_ENV, "").strip().lower() not in ("1", "true", "yes", "on")


def _package(ep: metadata.EntryPoint) -> tuple[str, str]:
    dist = getattr(ep, "dist", None)
    return (dist.metadata["Name"], dist.version) if dist is not None else ("?", "")


def load_entry_points(registry: Registry) -> None:
    """Register every plugin component lazily (a registry loader)."""
    problems.clear()
    if not plugins_enabled():
        return
    for ep in metadata.entry_points(group=COMPONENTS_GROUP):
        package, version = _package(ep)
        group, _, name = ep.name.partition(".")
        if not name or ":" not in ep.value:
            problems.append(PluginProblem(package, ep.name, f"entry point must read 'group.name = module:attr', not '{ep.name} = {ep.value}'"))
            continue
        if group in RENAMED_GROUPS:
            new = RENAMED_GROUPS[group]
            warnings.warn(
                f"plugin {package}: entry point '{ep.name}' uses the old group '{group}'; declare it as '{new}.{name}'.",
                FutureWarning,
                stacklevel=2,
            )
            group = new
        try:
            registry.register_lazy(group, name, ep.value, package=package, version=version)
        except ConfigError as err:  # unknown group or a clash: listed by `latcoop plugins`, raised on use
            problems.append(PluginProblem(package, ep.name, str(err)))
            if group in GROUPS:
                registry.mark_conflict(group, name, str(err))


def config_packages() -> list[tuple[str, str]]:
    """(distribution, module) of every plugin's config package."""
    if not plugins_enabled():
        return []
    return [(_package(ep)[0], ep.value) for ep in metadata.entry_points(group=CONFIGS_GROUP)]
