"""The CLI-facing commands: generate fills the cache, show writes a picture, stats measures."""

from __future__ import annotations

import numpy as np
import pytest

from latcoop.bench.world_stats import measure, print_stats, visibility
from latcoop.cli.data_commands import generate, show
from latcoop.core.errors import ConfigError
from latcoop.core.presets import preset as load_preset


def test_generate_fills_the_cache_and_show_writes_a_png(tmp_path):
    cfg = load_preset("data", "tiny")  # a DictConfig, as the CLI passes it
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
    assert vis["visible_gt_cars"] > 0 and vis["seen_by_ego"] + vis["seen_only_by_neighbours"] == pytest.approx(1.0)
    assert 0 <= vis["seen_only_by_neighbours_moving"] <= vis["seen_only_by_neighbours"]
    assert lat["mean_displacement_m"] > 0 and 3.8 <= lat["mean_car_length_m"] <= 5.2
    # tiny: 1 m cells; the default encoder's collaboration layer is at stride 4 -> 4 m per layer cell
    assert lat["mean_displacement_cells"] == pytest.approx(lat["mean_displacement_m"] / 4.0)
    assert set(result["displacement"]) == {"1", "5", "10"}
    assert result["displacement"]["1"]["mean_displacement_m"] < result["displacement"]["5"]["mean_displacement_m"]
    assert result["disk"]["files"] >= 4 and result["disk"]["megabytes"] > 0


def test_visibility_shares_match_a_count_car_by_car():
    """The vectorised shares against a plain loop over scenes, egos, frames and cars."""
    from latcoop.bench.world_stats import MOVING_SPEED, load_preset
    from latcoop.data.world.boxes import to_frame
    from latcoop.data.world.config import world_config
    from latcoop.data.world.scene import generate_scene

    args = load_preset("tiny")
    cfg = world_config(**{k: args[k] for k in ("frames", "town", "traffic", "agents", "lidar", "grid")})
    scenes = [generate_scene(cfg, seed) for seed in (5, 6)]
    first = 7
    visible = ego_seen = only_moving = ego_frames = 0
    for sc in scenes:
        for ego in np.flatnonzero(sc["agent_car"] >= 0):
            for t in range(first, cfg.frames):
                ego_frames += 1
                local = to_frame(sc["car_boxes"][t].astype(np.float64), sc["agent_pose"][ego, t].astype(np.float64))
                for n in range(local.shape[0]):
                    in_square = abs(local[n, 0]) <= cfg.grid.range and abs(local[n, 1]) <= cfg.grid.range
                    if not in_square or n == sc["agent_car"][ego] or sc["counts"][:, t, n].sum() == 0:
                        continue
                    visible += 1
                    own = sc["counts"][ego, t, n] >= 1
                    ego_seen += int(own)
                    moving = not sc["car_parked"][n] and sc["car_speed"][t, n] >= MOVING_SPEED
                    only_moving += int(not own and moving)
    vis = visibility(scenes, cfg.grid.range, first)
    assert vis["visible_gt_cars"] == visible > 0 and vis["ego_frames"] == ego_frames
    assert vis["seen_by_ego"] == pytest.approx(ego_seen / visible)
    assert vis["seen_only_by_neighbours_moving"] == pytest.approx(only_moving / visible)
    assert vis["visible_cars_per_ego_frame"] == pytest.approx(visible / ego_frames)


def test_print_stats_takes_a_data_config(capsys):
    result = print_stats(load_preset("data", "tiny"), split="val", speed_scenes=1)
    assert "only by neighbours and moving" in capsys.readouterr().out and result["generation"]["agent_frames_per_s"] > 0


def test_progress_without_a_terminal_logs_about_ten_lines(caplog):
    import logging

    from latcoop.data.progress import progress

    with caplog.at_level(logging.INFO, logger="latcoop"):
        assert list(progress(list(range(25)), "scenes", quiet_s=0.0)) == list(range(25))
        lines = [r.getMessage() for r in caplog.records if r.name == "latcoop"]
        assert 10 <= len(lines) <= 13 and lines[-1].startswith("scenes: 25/25")
        caplog.clear()
        assert list(progress(list(range(25)), "scenes")) == list(range(25))  # quick: nothing to report
        assert not [r for r in caplog.records if r.name == "latcoop"]


def test_the_terminal_bar_counts_epochs_from_one():
    from types import SimpleNamespace

    from latcoop.run.callbacks.progress import EpochBar

    bar = EpochBar()
    bar._trainer = SimpleNamespace(max_epochs=2)
    assert bar._get_train_description(0).strip() == "Epoch 1/2"
    assert bar._get_train_description(1).strip() == "Epoch 2/2"
