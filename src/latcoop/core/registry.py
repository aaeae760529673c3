"""The component registry: a plain ``name -> factory`` map per group.

Built-in components register themselves with ``@register(group, name)`` in their own file; the
registry imports ``latcoop.components`` the first time it is asked for anything. Third-party
components can be registered *lazily* by an import path (``"pkg.module:Class"``), so that reading
their metadata never imports their code; the import happens only when the component is chosen.
Registering a name twice is an error, never a silent override. The entry-point reader
(``latcoop.core.plugins.load_entry_points``) is added to ``REGISTRY`` as a loader by ``latcoop/__init__.py``,
so that this module never imports the plugin machinery.
"""

from __future__ import annotations

import difflib
import importlib
import inspect
import pkgutil
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Union

from latcoop.core.errors import ConfigError

GROUPS = ("encoder", "compensator", "fuser", "head", "data", "channel", "pose_error")
# Modules (and packages, walked) whose import registers the built-in components.
BUILTIN_MODULES = (
    "latcoop.components", "latcoop.latency.channel", "latcoop.latency.pose_error", "latcoop.data.synthetic", "latcoop.data.random",
    "latcoop.data.v2xsim",
)


@dataclass
class Entry:
    """One registered component: where it comes from and how to make it."""

    group: str
    name: str
    package: str
    target: Union[Callable[..., Any], str]  # a factory, or "module:attr" imported on first use
    version: str = ""

    def load(self) -> Callable[..., Any]:
        """Return the factory, importing it now if it was registered lazily."""
        if isinstance(self.target, str):
            module_name, _, attr = self.target.partition(":")
            try:
                module = importlib.import_module(module_name)
                self.target = getattr(module, attr)
            except Exception as err:  # a broken plugin must name itself, not crash the run obscurely
                raise ConfigError(
                    f"{self.group} '{self.name}' from package '{self.package}' failed to load "
                    f"('{self.target}'): {type(err).__name__}: {err}. Fix or uninstall that package, "
                    "or choose another component."
                ) from err
        return self.target


class Registry:
    """Factories by group and name."""

    def __init__(self, groups: tuple[str, ...] = GROUPS) -> None:
        self._entries: dict[str, dict[str, Entry]] = {g: {} for g in groups}
        self._builtins_loaded = False
        self._loaders: list[Callable[[Registry], None]] = []
        # Names claimed by two packages: unusable until one is renamed (no silent override).
        self._conflicts: dict[tuple[str, str], str] = {}

    # -- registration -------------------------------------------------------------------------
    def add(self, entry: Entry) -> None:
        """Add an entry; a taken name is an error naming both packages."""
        group = self._group(entry.group)
        if entry.name in group:
            other = group[entry.name]
            raise ConfigError(
                f"{entry.group} '{entry.name}' is registered twice: by package '{other.package}' "
                f"and by package '{entry.package}'. Component names must be unique; rename one."
            )
        group[entry.name] = entry

    def register(self, group: str, name: str, package: str = "latcoop") -> Callable:
        """Class/function decorator: ``@register("fuser", "disconet")``."""

        def decorator(factory: Callable) -> Callable:
            self.add(Entry(group, name, package, factory))
            return factory

        return decorator

    def register_lazy(self, group: str, name: str, target: str, package: str, version: str = "") -> None:
        """Register ``"module:attr"`` without importing it (used for plugin packages)."""
        self.add(Entry(group, name, package, target, version))

    def mark_conflict(self, group: str, name: str, message: str) -> None:
        """Make ``group/name`` fail with ``message`` (two packages claim it)."""
        self._conflicts[(group, name)] = message

    def add_loader(self, loader: Callable[[Registry], None]) -> None:
        """A function run once before the first look-up (e.g. reading entry points)."""
        self._loaders.append(loader)

    # -- look-up ------------------------------------------------------------------------------
    def entries(self, group: str) -> dict[str, Entry]:
        """All entries of ``group`` by name (loading built-ins first)."""
        self._ensure_loaded()
        return dict(self._group(group))

    def names(self, group: str) -> list[str]:
        return sorted(self.entries(group))

    def get(self, group: str, name: str) -> Callable[..., Any]:
        """The factory for ``name`` in ``group``; an unknown name lists the available ones."""
        entries = self.entries(group)
        if (group, name) in self._conflicts:
            raise ConfigError(self._conflicts[(group, name)])
        if name not in entries:
            raise ConfigError(unknown_choice_message(group, name, sorted(entries)))
        return entries[name].load()

    def build(self, group: str, cfg: Mapping[str, Any], **extra: Any) -> Any:
        """Build ``cfg['name']`` of ``group`` with the other keys (plus ``extra``) as arguments."""
        args = dict(cfg)
        if "name" not in args:
            raise ConfigError(f"The {group} config has no 'name' key; it needs one of: {', '.join(self.names(group))}.")
        name = args.pop("name")
        factory = self.get(group, name)
        args.update(extra)
        check_arguments(factory, args, where=f"{group} '{name}'", prefix=group)
        return factory(**args)

    def _group(self, group: str) -> dict[str, Entry]:
        if group not in self._entries:
            raise ConfigError(unknown_choice_message("registry group", group, sorted(self._entries)))
        return self._entries[group]

    def _ensure_loaded(self) -> None:
        if self._builtins_loaded:
            return
        # Import every built-in component file once; each registers itself on import (a module
        # already imported is not run again, so a retry after a failed import registers nothing twice).
        for module_name in BUILTIN_MODULES:
            module = importlib.import_module(module_name)
            for info in pkgutil.walk_packages(getattr(module, "__path__", []), module_name + "."):
                importlib.import_module(info.name)
        self._builtins_loaded = True
        for loader in self._loaders:
            loader(self)


def unknown_choice_message(kind: str, name: str, available: list[str]) -> str:
    """One paragraph: the unknown name, the closest match and every available choice."""
    close = difflib.get_close_matches(str(name), available, n=1, cutoff=0.5)
    hint = f" Did you mean '{close[0]}'?" if close else ""
    return f"Unknown {kind} '{name}'.{hint} Available: {', '.join(available) or '(none)'}."


def _matches(value: Any, annotation: Any) -> bool:
    """Loose runtime check of a config value against a simple type hint (unknown hints pass)."""
    if annotation is inspect.Parameter.empty or annotation is Any:
        return True
    origin = typing.get_origin(annotation)
    if origin in (Union, types.UnionType):
        return any(_matches(value, a) for a in typing.get_args(annotation))
    if origin is typing.Literal:
        return value in typing.get_args(annotation)
    if annotation is type(None):
        return value is None
    if annotation is bool:
        return isinstance(value, bool)
    if annotation is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if annotation is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if annotation is str:
        return isinstance(value, str)
    if origin in (list, tuple, typing.Sequence) or annotation in (list, tuple):
        from omegaconf import ListConfig

        return isinstance(value, (list, tuple, ListConfig))
    return True


def check_arguments(factory: Callable, args: Mapping[str, Any], where: str, prefix: str = "", complete: bool = True) -> None:
    """Fail with one clear message if ``args`` do not fit ``factory``'s signature (``complete``
    false: arguments the builder adds itself may be missing)."""
    target = factory.__init__ if inspect.isclass(factory) else factory
    signature = inspect.signature(target)
    params = {n: p for n, p in signature.parameters.items() if n != "self"}
    takes_kwargs = any(p.kind is p.VAR_KEYWORD for p in params.values())
    accepted = [n for n, p in params.items() if p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)]
    unknown = [k for k in args if k not in params]
    if unknown and not takes_kwargs:
        raise ConfigError(
            f"{where} does not take {', '.join(repr(u) for u in unknown)}. "
            f"Its arguments are: {', '.join(accepted)}."
        )
    missing = [n for n in accepted if params[n].default is inspect.Parameter.empty and n not in args]
    if missing and complete:
        raise ConfigError(f"{where} needs {', '.join(missing)}; add them to its config.")
    try:
        hints = typing.get_type_hints(target)
    except Exception:  # unresolvable forward references: skip type checks rather than fail
        hints = {}
    for key, value in args.items():
        shown = f"{prefix}.{key}" if prefix else key
        if isinstance(value, float) and value != value:
            raise ConfigError(f"{where}: {shown}=nan is not a number a run can use. Fix the override or the YAML.")
        if key in hints and not _matches(value, hints[key]):
            raise ConfigError(
                f"{where}: {shown}={value!r} ({type(value).__name__}) does not fit the expected type "
                f"{_type_name(hints[key])}. Fix the override or the YAML."
            )


def _type_name(annotation: Any) -> str:
    """A type hint as a reader wants it: ``bool``, ``int or None``, ``one of '32-true', '16-mixed'``."""
    origin = typing.get_origin(annotation)
    if origin in (Union, types.UnionType):
        return " or ".join(dict.fromkeys(_type_name(a) for a in typing.get_args(annotation)))
    if origin is typing.Literal:
        return "one of " + ", ".join(repr(v) for v in typing.get_args(annotation))
    if annotation is type(None):
        return "None"
    return getattr(annotation, "__name__", None) or str(annotation).replace("typing.", "")


REGISTRY = Registry()
register = REGISTRY.register
build = REGISTRY.build
get = REGISTRY.get
names = REGISTRY.names
