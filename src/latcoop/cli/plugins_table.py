"""`latcoop plugins`: every registered component per group, with its source package and version."""

from __future__ import annotations

from rich.console import Console
from rich.table import Table

from latcoop import __version__
from latcoop.core.plugins import problems
from latcoop.core.registry import GROUPS, REGISTRY


def config_options(group: str) -> dict[str, list[str]]:
    """{registered name: the config options (``conf/<group>/*.yaml``) that build it}."""
    from omegaconf import OmegaConf

    from latcoop.core.presets import package
    from latcoop.core.searchpath import config_roots

    found: dict[str, list[str]] = {}
    for root in config_roots():
        folder = root / group  # a registry group is also its config group
        for file in sorted(folder.glob("*.yaml")) if folder.is_dir() else []:
            node = OmegaConf.load(file)
            if package(file) == "_global_":  # data/tiny.yaml: its group's node sits under the group's name
                node = node.get(folder.name) or {}
            name = node.get("name")
            if name is not None:
                found.setdefault(str(name), []).append(file.stem)
    return found


def print_plugins() -> None:
    """Print the component table (with the command-line options that build each component) and
    any plugin that failed to register."""
    console = Console()
    table = Table(title="latcoop components")
    for column in ("group", "name", "command-line options", "package", "version"):
        # names never wrap or shorten (scripts and tests grep them); the options column folds
        if column == "command-line options":
            table.add_column(column, overflow="fold")
        else:
            table.add_column(column, no_wrap=True)
    for group in GROUPS:
        options = config_options(group)
        for name, entry in sorted(REGISTRY.entries(group).items()):
            version = entry.version or (__version__ if entry.package == "latcoop" else "")
            chosen = ", ".join(f"{group}={o}" for o in options.get(name, [])) or f"{group}.name={name} (no preset)"
            table.add_row(group, name, chosen, entry.package, version)
    console.print(table)
    for problem in problems:
        console.print(f"[red]plugin problem[/red] {problem.package} ({problem.entry}): {problem.reason}")
