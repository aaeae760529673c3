"""`latcoop plugins`: every registered component per group, with its source package and version."""

from __future__ import annotations

from rich.console import Console
from rich.table import Table

from latcoop import __version__
from latcoop.plugins import problems
from latcoop.registry import GROUPS, REGISTRY


def print_plugins() -> None:
    """Print the component table and any plugin that failed to register."""
    console = Console()
    table = Table(title="latcoop components")
    for column in ("group", "name", "package", "version"):
        table.add_column(column)
    for group in GROUPS:
        for name, entry in sorted(REGISTRY.entries(group).items()):
            version = entry.version or (__version__ if entry.package == "latcoop" else "")
            table.add_row(group, name, entry.package, version)
    console.print(table)
    for problem in problems:
        console.print(f"[red]plugin problem[/red] {problem.package} ({problem.entry}): {problem.reason}")
