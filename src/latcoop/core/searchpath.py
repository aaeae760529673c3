"""Where Hydra looks for configs: latcoop's own conf/ plus every plugin's config package.

latcoop registers a SearchPathPlugin itself (before ``hydra.main``) instead of relying on the
``hydra_plugins`` namespace package, which misses editable installs.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from hydra.core.config_search_path import ConfigSearchPath
from hydra.core.plugins import Plugins
from hydra.plugins.search_path_plugin import SearchPathPlugin

from latcoop.core.errors import ConfigError
from latcoop.core.plugins import config_packages


class LatcoopPluginConfigs(SearchPathPlugin):
    """Appends each plugin's config package to Hydra's search path."""

    def manipulate_search_path(self, search_path: ConfigSearchPath) -> None:
        for _, module in config_packages():
            search_path.append(provider=f"latcoop-plugin:{module}", path=f"pkg://{module}")


_registered = False


def register_search_path() -> None:
    """Register the search-path plugin once per process."""
    global _registered
    if not _registered:
        Plugins.instance().register(LatcoopPluginConfigs)
        _registered = True


def conf_root() -> Path:
    """latcoop's own config folder (inside the installed package)."""
    return Path(str(resources.files("latcoop.conf")))


def config_roots() -> list[Path]:
    """Folders holding config groups: latcoop's, then each plugin's."""
    roots = [conf_root()]
    for package, module in config_packages():
        try:
            roots.append(Path(str(resources.files(module))))
        except Exception as err:
            raise ConfigError(f"Plugin package '{package}' declares config package '{module}', which cannot be found ({err}).") from err
    return roots
