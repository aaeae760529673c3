"""The component contract (latcoop/core/contracts.py): docs/plugins.md shows exactly its Protocols, every
built-in component keeps it, and a part that lacks an attribute is refused by name."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from helpers import compose_config
from torch import nn

from latcoop.cli.main import config_groups
from latcoop.core import contracts, registry
from latcoop.core.errors import ConfigError
from latcoop.model.detector import CollaborativeDetector
from latcoop.run.build import build_model, plain

PLUGINS_MD = Path(__file__).resolve().parents[2] / "docs" / "plugins.md"
PROTOCOLS = [contracts.Encoder, contracts.FeatureCompensator, contracts.DetectionCompensator, contracts.FeatureFuser,
             contracts.EarlyFuser, contracts.LateFuser, contracts.Head]
PARTS = ("encoder", "compensator", "fuser", "head")


def contract_table() -> dict[str, dict[str, set[str]]]:
    """docs/plugins.md's contract table: protocol name -> the attributes and methods of its row."""
    section = PLUGINS_MD.read_text().split("## 3. The contracts", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("|") and not line.startswith("|---")]
    header = [cell.strip() for cell in rows[0].strip("|").split("|")]
    table = {}
    for line in rows[1:]:
        cell = dict(zip(header, (c.strip() for c in line.strip("|").split("|")), strict=True))
        names = re.findall(r"`(\w+)[^`]*`", cell["attributes"])
        calls = re.findall(r"`?(\w+)\(", cell["call"])
        table[cell["protocol"].strip("`")] = {"attributes": set(names), "methods": set(calls)}
    return table


def test_the_plugin_page_shows_every_protocol_and_nothing_else():
    table = contract_table()
    assert set(table) == {p.__name__ for p in PROTOCOLS}
    assert set(PROTOCOLS) == set(contracts.PLAIN.values()) | {p for _, by in contracts.SELECTORS.values() for p in by.values()}
    for protocol in PROTOCOLS:
        row = table[protocol.__name__]
        assert row["attributes"] == set(contracts.attributes(protocol)), f"docs/plugins.md, row {protocol.__name__}"
        assert row["methods"] == set(contracts.methods(protocol)), f"docs/plugins.md, row {protocol.__name__}"


def test_the_page_states_the_selector_values():
    """`level = "feature"` in the page is the Literal of the protocol, for every compensator and fuser row."""
    text = PLUGINS_MD.read_text()
    for selector, protocols in contracts.SELECTORS.values():
        for value, protocol in protocols.items():
            assert f'`{selector} = "{value}"`' in text
            assert contracts.attributes(protocol)[selector] == f"Literal['{value}']"


def test_the_dead_attributes_are_gone():
    """uses_attention and compatible_fusers were read by nothing; no component declares them."""
    for group in PARTS:
        for name in registry.names(group):
            factory = registry.get(group, name)
            assert not hasattr(factory, "uses_attention") and not hasattr(factory, "compatible_fusers"), f"{group} {name}"


@pytest.mark.parametrize(("group", "option"), [(g, o) for g in PARTS for o in config_groups()[g]])
def test_every_builtin_component_keeps_its_contract(group, option, tmp_path):
    cfg = compose_config([f"{group}={option}"], tmp_path)
    part = registry.build(group, plain(cfg[group]))
    contracts.check(group, part)  # raises on a missing attribute
    assert isinstance(contracts.protocol_of(group, part), type)


class NoFlag(nn.Module):
    """A third-party feature fuser that forgot ``uses_neighbours``."""

    stage = "feature"
    has_attention = False

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.channels = channels

    def forward(self, ego, neighbours, mask, attention=None):
        return ego


class Complete(NoFlag):
    uses_neighbours = True


class NoAttentionNet(Complete):
    has_attention = True  # but no attention(ego, candidate)


class Middle(Complete):
    stage = "middle"


@pytest.mark.parametrize(("fuser", "message"), [
    (NoFlag, r"fuser NoFlag .* has no attribute 'uses_neighbours' \(bool\), which the FeatureFuser contract needs"),
    (NoAttentionNet, r"has no attribute 'attention' \(a method, since has_attention is True\)"),
    (Middle, r"fuser Middle has stage = 'middle'; it must be 'feature' or 'input' or 'output'"),
    (Complete, None),
])
def test_a_part_without_an_attribute_is_refused_by_name(fuser, message, tmp_path):
    model = build_model(compose_config(["data=random", "data.grid.cell=2.0", "fuser=mean"], tmp_path))
    parts = {p: getattr(model, p) for p in PARTS} | {"fuser": fuser(model.encoder.channels)}
    if message is None:
        CollaborativeDetector(**parts)
        return
    with pytest.raises(ConfigError, match=message):
        CollaborativeDetector(**parts)


def test_a_compensator_without_a_level_is_refused_by_name():
    class Flow(nn.Module):
        passthrough = False

    with pytest.raises(ConfigError, match=r"compensator Flow .* has no attribute 'level' \('feature' or 'detection'\), which every compensator needs"):
        contracts.check("compensator", Flow())


def test_the_message_size_reads_the_fuser_class():
    class Gated(nn.Module):
        stage = "feature"

    with pytest.raises(ConfigError, match=r"fuser Gated .* has no attribute 'uses_neighbours' \(a class attribute\)"):
        contracts.check_class("fuser", Gated, ("stage", "uses_neighbours"))
