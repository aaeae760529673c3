"""The CLI-facing commands: generate fills the cache, show writes a picture, stats measures."""

from __future__ import annotations

from pathlib import Path

import pytest
from omegaconf import OmegaConf

from latcoop.data.commands import generate, show
from latcoop.data.stats import displacement, measure, print_stats, visibility
from latcoop.errors import ConfigError

TINY = Path(__file__).resolve().parents[2] / "conf" / "data" / "tiny.yaml"


def test_generate_fills_the_cache_and_show_writes_a_png(tmp_path):
    cfg = OmegaConf.load(TINY)  # a DictConfig, as the CLI passes it
    files = generate(cfg)
    assert len(files) == 4 and all(f.suffix == ".npz" and f.exists() for f in files)
    assert generate(cfg) == files  # second run: the same files, reused
    out = show(cfg, tmp_path / "scene.png", scene=0, t=12, tau=5)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000
    with pytest.raises(ConfigError, match="must lie in"):
        show(cfg, tmp_path / "x.png", t=3, tau=5)
    with pytest.raises(ConfigError, match="does not exist"):
        show(cfg, tmp_path / "x.png", scene=7)
    with pytest.raises(ConfigError, match="synthetic"):
        generate({"name": "random"})


def test_stats_on_the_tiny_world():
    result = measure("tiny", split="train", speed_scenes=0)
    vis, lat = result["visibility"], result["latency"]
    assert 0 <= vis["seen_by_ego"] <= vis["seen_by_any_agent"] <= 1 and vis["gt_cars_in_ego_range"] > 0
    assert lat["mean_displacement_m"] > 0 and 3.8 <= lat["mean_car_length_m"] <= 5.2
    assert result["disk"]["files"] >= 4 and result["disk"]["megabytes"] > 0
    assert callable(visibility) and callable(displacement)


def test_print_stats_takes_a_data_config(capsys):
    result = print_stats(OmegaConf.load(TINY), split="val", speed_scenes=1)
    assert "gap" in capsys.readouterr().out and result["generation"]["agent_frames_per_s"] > 0
