"""Measure the synthetic world: does collaboration matter, does latency hurt, how fast, how big.

    python -m latcoop.data.stats                    # the default preset, test split
    python -m latcoop.data.stats --preset tiny --split train --speed-scenes 1
    latcoop data stats data=default                 # the same through the CLI (print_stats)

(a) Of the ground-truth cars in each ego's grid square (rule ``all``), the share the ego itself
sees (>= 1 LiDAR point) and the share at least one agent of the scene (connected vehicle or RSU)
sees. (b) Mean displacement of moving (non-parked) cars between t - tau and t, against the mean
car length. (c) Generation speed (agent-frames per second, fresh scenes, one process) and the
cache's disk use for the preset.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from latcoop.data.channel import IdealChannel
from latcoop.data.datamodule import SyntheticDataModule
from latcoop.data.groundtruth import ground_truth
from latcoop.data.world.cache import cache_root
from latcoop.data.world.config import _plain
from latcoop.data.world.scene import generate_scene, scene_seed

CONF = Path(__file__).resolve().parents[3] / "conf"


def load_preset(name_or_path: str) -> dict[str, Any]:
    """A data preset (``conf/data/<name>.yaml`` or a YAML path) as constructor arguments."""
    from omegaconf import OmegaConf

    path = Path(name_or_path)
    if not path.suffix:
        path = CONF / "data" / f"{name_or_path}.yaml"
        if not path.exists():  # installed wheel: configs ship as latcoop.conf
            import latcoop.conf

            path = Path(latcoop.conf.__file__).parent / "data" / f"{name_or_path}.yaml"
    args = OmegaConf.to_container(OmegaConf.load(path), resolve=True)
    args.pop("name", None)
    return args


def visibility(scenes: list[dict[str, np.ndarray]], range_m: float) -> dict[str, float]:
    """Shares of in-range ground-truth cars seen by the ego alone and by >= 1 agent."""
    seen_ego = seen_any = total = 0
    for scene in scenes:
        frames = scene["counts"].shape[1]
        egos = np.flatnonzero(scene["agent_car"] >= 0)
        ego_idx, t_idx = (g.ravel() for g in np.meshgrid(egos, np.arange(frames), indexing="ij"))
        _, mask = ground_truth(scene, ego_idx, t_idx, range_m, "all")  # [P, N]
        own = scene["counts"][ego_idx, t_idx] >= 1
        anyone = scene["counts"][:, t_idx].sum(axis=0) >= 1
        total += int(mask.sum())
        seen_ego += int((mask & own).sum())
        seen_any += int((mask & anyone).sum())
    return {
        "gt_cars_in_ego_range": total,
        "seen_by_ego": seen_ego / max(total, 1),
        "seen_by_any_agent": seen_any / max(total, 1),
    }


def displacement(scenes: list[dict[str, np.ndarray]], tau: int) -> dict[str, float]:
    """Mean displacement of moving cars over ``tau`` frames, and the mean car length."""
    moves, lengths = [], []
    for scene in scenes:
        boxes = scene["car_boxes"][:, ~scene["car_parked"]]
        moves.append(np.linalg.norm(boxes[tau:, :, :2] - boxes[:-tau, :, :2], axis=-1).ravel())
        lengths.append(boxes[0, :, 2])
    move = np.concatenate(moves)
    return {
        "tau": tau,
        "mean_displacement_m": float(move.mean()),
        "median_displacement_m": float(np.median(move)),
        "share_below_0.5m": float((move < 0.5).mean()),
        "mean_car_length_m": float(np.concatenate(lengths).mean()),
    }


def speed(dm: SyntheticDataModule, scenes: int) -> dict[str, float]:
    """Agent-frames per second generating fresh (uncached) scenes in this process."""
    started = time.perf_counter()
    for i in range(scenes):
        generate_scene(dm.world, scene_seed(10_000, i))
    elapsed = time.perf_counter() - started
    agent_frames = scenes * dm.world.frames * dm.world.agents.count
    return {"agent_frames": agent_frames, "seconds": elapsed, "agent_frames_per_s": agent_frames / elapsed}


def disk_use(dm: SyntheticDataModule) -> dict[str, Any]:
    folder = cache_root(dm.cache_dir) / f"world-{dm.world.key()}"
    files = sorted(folder.glob("*.npz"))
    return {"files": len(files), "megabytes": sum(f.stat().st_size for f in files) / 2**20, "folder": str(folder)}


def measure(preset: str = "default", split: str = "test", tau: int = 5, speed_scenes: int = 2, cache_dir: str | None = None) -> dict:
    """All measurements of a preset name or YAML path (generates its missing scenes first)."""
    args = load_preset(preset)
    if cache_dir:
        args["cache_dir"] = cache_dir
    return {"preset": preset, **measure_config(args, split, tau, speed_scenes)}


def measure_config(cfg_data: Any, split: str = "test", tau: int = 5, speed_scenes: int = 2) -> dict:
    """All measurements of a data config (DictConfig or dict with the synthetic world's keys)."""
    args = dict(_plain(cfg_data))
    args.pop("name", None)
    dm = SyntheticDataModule(channel=IdealChannel(), **args)
    started = time.perf_counter()
    dm.prepare_data()
    prepare_s = time.perf_counter() - started
    scenes = dm.load_split(split)
    out = {
        "split": split,
        "scenes": len(scenes),
        "world_key": dm.world.key(),
        "prepare_data_s": prepare_s,
        "visibility": visibility(scenes, dm.world.grid.range),
        "latency": displacement(scenes, tau),
        "disk": disk_use(dm),
    }
    if speed_scenes > 0:
        out["generation"] = speed(dm, speed_scenes)
    return out


def summary(result: dict) -> str:
    """One line: the collaboration gap and the latency displacement."""
    vis, lat = result["visibility"], result["latency"]
    gap = 100 * (vis["seen_by_any_agent"] - vis["seen_by_ego"])
    return (
        f"seen by ego {100 * vis['seen_by_ego']:.1f}% | by >= 1 agent {100 * vis['seen_by_any_agent']:.1f}% | "
        f"gap {gap:.1f} points | displacement over tau={lat['tau']}: {lat['mean_displacement_m']:.2f} m "
        f"(car length {lat['mean_car_length_m']:.2f} m)"
    )


def print_stats(cfg_data: Any, split: str = "test", tau: int = 5, speed_scenes: int = 1) -> dict:
    """Measure a data config and print the JSON plus a one-line summary (``latcoop data stats``)."""
    result = measure_config(cfg_data, split, tau, speed_scenes)
    print(json.dumps(result, indent=2))
    print(summary(result))
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Measure a synthetic world preset.")
    parser.add_argument("--preset", default="default", help="conf/data/<preset>.yaml or a YAML path")
    parser.add_argument("--split", default="test", choices=["train", "val", "test"])
    parser.add_argument("--tau", type=int, default=5)
    parser.add_argument("--speed-scenes", type=int, default=2, help="fresh scenes timed for the speed figure")
    parser.add_argument("--cache-dir", default=None)
    opts = parser.parse_args(argv)
    result = measure(opts.preset, opts.split, opts.tau, opts.speed_scenes, opts.cache_dir)
    print(json.dumps(result, indent=2))
    print(summary(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
