"""One latency block in the root config: the frame period and the largest latency are stated once
(conf/config.yaml `latency`), the data presets, channels, compensators and the curriculum
interpolate them, and code defaults read them from there (latcoop.latency.frames); data=tiny sets its own horizon there; the data module refuses a frame period
its data cannot have."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from helpers import compose_config
from omegaconf import DictConfig, ListConfig, OmegaConf

from latcoop.core.errors import ConfigError
from latcoop.core.fingerprint import world_fingerprint
from latcoop.core.presets import preset
from latcoop.core.searchpath import conf_root
from latcoop.data.synthetic import SyntheticDataModule
from latcoop.data.v2xsim import V2XSimDataModule
from latcoop.data.world import traffic
from latcoop.latency import frames as latency
from latcoop.latency.channel import IdealChannel
from latcoop.run.build import build_datamodule, plain

SRC = Path(__file__).resolve().parents[2] / "src" / "latcoop"
# Keys that state a latency horizon or a frame period, wherever they sit (curriculum, channels, ...).
LATENCY_KEYS = {"max_tau", "frame_s", "stop", "then_max", "high"}
# Where each part reads the horizon in a composed config.
HORIZONS = ("data.max_tau", "channel.max_tau", "compensator.max_tau", "callbacks.latency_curriculum.stop",
            "callbacks.latency_curriculum.then_max")
WITH_ALL = ["channel=exponential", "compensator=syncnet", "callbacks=curriculum"]


def leaves(node, path=""):
    """(dotted key, value) of every leaf of a YAML node."""
    if isinstance(node, DictConfig):
        for key in node:
            yield from leaves(node._get_node(key), f"{path}.{key}" if path else str(key))
    elif isinstance(node, ListConfig):
        yield from ((f"{path}[{i}]", v) for i, v in enumerate(node._iter_ex(resolve=False)))
    else:
        yield path, node._value()


@pytest.mark.parametrize("path", sorted(conf_root().rglob("*.yaml")), ids=lambda p: str(p.relative_to(conf_root())))
def test_only_the_latency_block_states_the_numbers(path):
    for key, value in leaves(OmegaConf.load(path)):
        if key.split(".")[-1] in LATENCY_KEYS and not key.startswith("latency."):
            assert isinstance(value, str) and value.startswith("${latency."), f"{key}: {value!r} (interpolate the root latency block)"


def test_the_code_defaults_name_one_constant():
    typed = [f"{p.relative_to(SRC)}: {line.strip()}" for p in SRC.rglob("*.py") for line in p.read_text().splitlines()
             if re.search(r"\b(max_tau|stop|then_max|high)\s*:\s*int\s*=\s*\d", line)]
    assert not typed, typed  # latcoop.latency.frames.MAX_TAU instead


def test_the_code_reads_the_block_and_writes_no_number_of_its_own():
    written = [f"{p.relative_to(SRC)}: {line.strip()}" for p in SRC.rglob("*.py") for line in p.read_text().splitlines()
               if re.search(r"\b(FRAME_S|FRAME_DT|FRAME_SECONDS|MAX_TAU)\s*=\s*[\d.]", line)]
    assert not written, written  # the numbers live in conf/config.yaml's latency block only
    block = OmegaConf.load(conf_root() / "config.yaml").latency
    assert (latency.FRAME_S, latency.MAX_TAU) == (block.frame_s, block.max_tau) == (0.2, 10)
    assert traffic.FRAME_S is latency.FRAME_S and SyntheticDataModule.data_frame_s == latency.FRAME_S


def test_data_tiny_sets_the_horizon_of_every_part(tmp_path):
    default = compose_config(WITH_ALL, tmp_path)
    tiny = compose_config(["data=tiny", *WITH_ALL], tmp_path)
    seven = compose_config(["data=tiny", *WITH_ALL, "latency.max_tau=7"], tmp_path)
    for cfg, horizon in ((default, 10), (tiny, 5), (seven, 7)):
        assert {key: OmegaConf.select(cfg, key) for key in HORIZONS} == dict.fromkeys(HORIZONS, horizon)
    assert tiny.data.frame_s == default.latency.frame_s == 0.2
    assert OmegaConf.to_container(preset("data", "tiny"), resolve=True)["max_tau"] == 5  # read on its own too


def test_a_frame_period_the_data_cannot_have_is_one_line(tmp_path):
    with pytest.raises(ConfigError, match=r"latency.frame_s=0.1: the synthetic world has one frame every 0.2 s") as err:
        build_datamodule(compose_config(["data=tiny", "latency.frame_s=0.1"], tmp_path))
    assert len(str(err.value).splitlines()) == 1
    with pytest.raises(ConfigError, match=r"latency.frame_s=0.5: V2X-Sim 2.0 has one frame every 0.2 s"):
        V2XSimDataModule(channel=IdealChannel(), root=None, grid={"range": 32.0, "cell": 1.0, "z_cells": 4}, frame_s=0.5)
    assert build_datamodule(compose_config(["data=tiny"], tmp_path)).frame_s == 0.2


def test_the_frame_period_leaves_world_fingerprints_alone(tmp_path):
    """Results written before data.frame_s existed still share a report with new ones."""
    data = plain(compose_config([], tmp_path).data)
    assert world_fingerprint(data) == world_fingerprint({k: v for k, v in data.items() if k != "frame_s"})
