"""The component registry: unique names, helpful unknown-name errors, lazy imports, typed args."""

from __future__ import annotations

import sys

import pytest

from latcoop.core import registry
from latcoop.core.errors import ConfigError
from latcoop.core.registry import Entry, Registry


def make_registry() -> Registry:
    reg = Registry()
    reg._builtins_loaded = True  # an empty registry: no built-ins imported
    return reg


def test_duplicate_name_is_an_error_naming_both_packages():
    reg = make_registry()
    reg.register("fuser", "mine", package="pkg_a")(lambda: None)
    with pytest.raises(ConfigError, match="pkg_a.*pkg_b"):
        reg.register("fuser", "mine", package="pkg_b")(lambda: None)


def test_unknown_name_lists_choices_and_closest_match():
    reg = make_registry()
    for name in ("disconet", "v2vnet", "single"):
        reg.register("fuser", name)(lambda: None)
    with pytest.raises(ConfigError) as err:
        reg.get("fuser", "discnet")
    message = str(err.value)
    assert "Did you mean 'disconet'?" in message
    assert "disconet, single, v2vnet" in message


def test_unknown_group_is_an_error():
    with pytest.raises(ConfigError, match="Unknown registry group 'fusr'"):
        make_registry().get("fusr", "x")


def test_lazy_entry_is_imported_only_when_chosen(tmp_path, monkeypatch):
    module = tmp_path / "lazy_plugin_mod.py"
    module.write_text("class Thing:\n    def __init__(self, size: int = 1):\n        self.size = size\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    reg = make_registry()
    reg.register_lazy("fuser", "thing", "lazy_plugin_mod:Thing", package="lazy-plugin")
    assert "lazy_plugin_mod" not in sys.modules
    assert reg.names("fuser") == ["thing"]
    assert "lazy_plugin_mod" not in sys.modules
    assert reg.build("fuser", {"name": "thing", "size": 3}).size == 3
    assert "lazy_plugin_mod" in sys.modules


def test_broken_lazy_entry_names_its_package():
    entry = Entry("fuser", "broken", "broken-pkg", "no_such_module_xyz:Thing")
    with pytest.raises(ConfigError, match="broken-pkg"):
        entry.load()


def test_build_checks_argument_names_and_types():
    reg = make_registry()

    @reg.register("head", "h")
    class Head:
        def __init__(self, channels: int, score: float = 0.5, mode: str = "a"):
            self.channels = channels

    assert reg.build("head", {"name": "h", "channels": 4, "score": 1}).channels == 4
    with pytest.raises(ConfigError, match=r"head.channels='abc' \(str\)"):
        reg.build("head", {"name": "h", "channels": "abc"})
    with pytest.raises(ConfigError, match="does not take 'colour'.*channels, score, mode"):
        reg.build("head", {"name": "h", "channels": 4, "colour": 1})
    with pytest.raises(ConfigError, match="needs channels"):
        reg.build("head", {"name": "h"})
    with pytest.raises(ConfigError, match="no 'name' key"):
        reg.build("head", {"channels": 4})


def test_builtins_cover_every_group():
    for group in ("encoder", "compensator", "fuser", "head", "data", "channel", "pose_error"):
        assert registry.names(group), f"no built-in {group}"
