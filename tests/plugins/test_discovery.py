"""Plugin discovery from entry points: lazy, reported when broken, clashes are errors, can be disabled."""

from __future__ import annotations

import sys

import pytest

from latcoop.core import plugins
from latcoop.core.errors import ConfigError
from latcoop.core.registry import Registry


def fake_distribution(root, name: str, entries: dict[str, str], modules: dict[str, str] | None = None) -> None:
    """A minimal installed distribution (dist-info with entry points) under ``root``."""
    info = root / f"{name.replace('-', '_')}-0.3.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.3\n")
    lines = "\n".join(f"{k} = {v}" for k, v in entries.items())
    (info / "entry_points.txt").write_text(f"[latcoop.components]\n{lines}\n")
    for module, source in (modules or {}).items():
        (root / f"{module}.py").write_text(source)


@pytest.fixture
def registry_with_builtin() -> Registry:
    reg = Registry()
    reg._builtins_loaded = True
    reg.register("fuser", "disconet")(lambda: "builtin")
    return reg


def test_plugin_components_register_without_import(tmp_path, monkeypatch, registry_with_builtin):
    fake_distribution(tmp_path, "lab-flow", {"compensator.flow": "lab_flow_mod:Flow"},
                      {"lab_flow_mod": "class Flow:\n    def __init__(self, k: int = 2):\n        self.k = k\n"})
    monkeypatch.syspath_prepend(str(tmp_path))
    plugins.load_entry_points(registry_with_builtin)
    entry = registry_with_builtin.entries("compensator")["flow"]
    assert (entry.package, entry.version) == ("lab-flow", "0.3")
    assert "lab_flow_mod" not in sys.modules
    assert registry_with_builtin.build("compensator", {"name": "flow", "k": 5}).k == 5


def test_broken_plugin_is_reported_and_does_not_break_others(tmp_path, monkeypatch, registry_with_builtin):
    fake_distribution(tmp_path, "broken-plugin", {"fuser.broken": "broken_mod:Fuser"},
                      {"broken_mod": "import not_a_real_dependency_xyz\n"})
    monkeypatch.syspath_prepend(str(tmp_path))
    plugins.load_entry_points(registry_with_builtin)
    assert registry_with_builtin.get("fuser", "disconet")() == "builtin"
    with pytest.raises(ConfigError, match=r"fuser 'broken' from package 'broken-plugin' failed to load.*not_a_real_dependency_xyz"):
        registry_with_builtin.get("fuser", "broken")


def test_name_clash_is_an_error_naming_both_packages(tmp_path, monkeypatch, registry_with_builtin):
    fake_distribution(tmp_path, "shadow-plugin", {"fuser.disconet": "shadow_mod:Fuser"})
    monkeypatch.syspath_prepend(str(tmp_path))
    plugins.load_entry_points(registry_with_builtin)
    assert any(p.package == "shadow-plugin" for p in plugins.problems)
    with pytest.raises(ConfigError, match="'latcoop' and by package 'shadow-plugin'"):
        registry_with_builtin.get("fuser", "disconet")


def test_autoload_can_be_disabled(tmp_path, monkeypatch, registry_with_builtin):
    fake_distribution(tmp_path, "lab-flow2", {"compensator.flow2": "lab_flow2_mod:Flow"})
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv(plugins.DISABLE_ENV, "1")
    plugins.load_entry_points(registry_with_builtin)
    assert "flow2" not in registry_with_builtin.entries("compensator")


def test_a_data_module_registers_under_the_config_group_name(tmp_path, monkeypatch, registry_with_builtin):
    fake_distribution(tmp_path, "lab-data", {"data.lab": "lab_data_mod:LabData"})
    monkeypatch.syspath_prepend(str(tmp_path))
    plugins.load_entry_points(registry_with_builtin)
    assert registry_with_builtin.entries("data")["lab"].package == "lab-data"


def test_the_old_dataset_group_still_registers_with_one_warning(tmp_path, monkeypatch, registry_with_builtin):
    fake_distribution(tmp_path, "old-data", {"dataset.old": "old_data_mod:OldData"})
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.warns(FutureWarning, match=r"'dataset.old' uses the old group 'dataset'; declare it as 'data.old'") as caught:
        plugins.load_entry_points(registry_with_builtin)
    assert len(caught) == 1 and "\n" not in str(caught[0].message)
    assert registry_with_builtin.entries("data")["old"].package == "old-data"
    assert not plugins.problems


def test_an_unknown_group_lists_data_among_the_groups(registry_with_builtin):
    with pytest.raises(ConfigError, match=r"Unknown registry group 'dataset'\. Did you mean 'data'\?.*\bdata\b"):
        registry_with_builtin.entries("dataset")
