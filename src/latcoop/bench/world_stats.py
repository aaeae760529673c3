"""Measure the synthetic world: does collaboration matter, does latency hurt, how fast, how big.

    python -m latcoop.bench.world_stats             # the default preset, test split
    python -m latcoop.bench.world_stats --preset tiny --split train --speed-scenes 1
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

from latcoop.data.groundtruth import ground_truth
from latcoop.data.synthetic.datamodule import SyntheticDataModule
from latcoop.data.world.cache import cache_root
from latcoop.data.world.config import _plain
from latcoop.data.world.scene import generate_scene, scene_seed
from latcoop.latency.channel import IdealChannel


def load_preset(name_or_path: str) -> dict[str, Any]:
    """A data preset (``conf/data/<name>.yaml`` or a YAML path) as constructor arguments (its
    ``${latency.*}`` from the root config's latency block, as a run composes it)."""
    from omegaconf import OmegaConf

    from latcoop.core.presets import preset

    args = OmegaConf.to_container(preset("data", name_or_path), resolve=True)
    args.pop("name", None)
    return args


# A car counts as moving at frame t when its speed is at least this (queueing cars are not).
MOVING_SPEED = 1.0  # m/s
TAUS = (1, 5, 10)


def _sample_frames(scene: dict[str, np.ndarray], first: int) -> tuple[np.ndarray, np.ndarray]:
    """(ego, t) pairs of the dataset's samples: every connected vehicle at every t >= first."""
    frames = scene["counts"].shape[1]
    egos = np.flatnonzero(scene["agent_car"] >= 0)
    ego_idx, t_idx = (g.ravel() for g in np.meshgrid(egos, np.arange(first, frames), indexing="ij"))
    return ego_idx, t_idx


def visibility(scenes: list[dict[str, np.ndarray]], range_m: float, first: int = 0) -> dict[str, float]:
    """Who sees the ground truth: shares of visible cars in the ego's grid square (rule ``visible``).

    ``seen_only_by_neighbours_moving`` is what a latency compensator can win back at most: cars the
    ego itself does not see, that only stale messages carry, and that move (>= ``MOVING_SPEED``).
    Also the share seen by >= 1 agent among all in-range cars (rule ``all``), and cars per ego frame.
    """
    total = in_range = seen_ego = only_nb = only_nb_moving = seen_any = moving_n = parked_n = 0
    samples = 0
    for scene in scenes:
        ego_idx, t_idx = _sample_frames(scene, first)
        if len(ego_idx) == 0:
            continue
        _, everything = ground_truth(scene, ego_idx, t_idx, range_m, "all")  # [P, N]
        counts = scene["counts"][:, t_idx] >= 1  # [A, P, N]
        own = counts[ego_idx, np.arange(len(ego_idx))]
        anyone = counts.any(axis=0)
        visible = everything & anyone
        moving = (scene["car_speed"][t_idx] >= MOVING_SPEED) & ~scene["car_parked"][None]
        samples += len(ego_idx)
        in_range += int(everything.sum())
        seen_any += int(visible.sum())
        total += int(visible.sum())
        seen_ego += int((visible & own).sum())
        only_nb += int((visible & ~own).sum())
        only_nb_moving += int((visible & ~own & moving).sum())
        moving_n += int((visible & moving).sum())
        parked_n += int((visible & scene["car_parked"][None]).sum())
    share = lambda x: x / max(total, 1)  # noqa: E731
    return {
        "ego_frames": samples,
        "visible_gt_cars": total,
        "seen_by_ego": share(seen_ego),
        "seen_only_by_neighbours": share(only_nb),
        "seen_only_by_neighbours_moving": share(only_nb_moving),
        "seen_by_any_agent_of_all_in_range": seen_any / max(in_range, 1),
        "visible_cars_per_ego_frame": total / max(samples, 1),
        "visible_moving_per_ego_frame": moving_n / max(samples, 1),
        "visible_parked_per_ego_frame": parked_n / max(samples, 1),
    }


def displacement(scenes: list[dict[str, np.ndarray]], tau: int, layer_cell: float | None = None) -> dict[str, float]:
    """Displacement of non-parked cars between t - tau and t (all of them, queueing ones included).

    ``layer_cell`` (metres per collaboration-layer cell) adds the figures in cells.
    """
    moves, lengths = [], []
    for scene in scenes:
        boxes = scene["car_boxes"][:, ~scene["car_parked"]]
        moves.append(np.linalg.norm(boxes[tau:, :, :2] - boxes[:-tau, :, :2], axis=-1).ravel())
        lengths.append(boxes[0, :, 2])
    move = np.concatenate(moves)
    out = {
        "tau": tau,
        "mean_displacement_m": float(move.mean()),
        "median_displacement_m": float(np.median(move)),
        "share_below_0.5m": float((move < 0.5).mean()),
        "mean_car_length_m": float(np.concatenate(lengths).mean()),
    }
    if layer_cell:
        out["layer_cell_m"] = layer_cell
        out["mean_displacement_cells"] = out["mean_displacement_m"] / layer_cell
        out["median_displacement_cells"] = out["median_displacement_m"] / layer_cell
    return out


def traffic_counts(scenes: list[dict[str, np.ndarray]]) -> dict[str, float]:
    """Cars in the whole town per frame: moving (>= MOVING_SPEED), queueing and parked, and speeds."""
    moving, queueing, parked, speeds = [], [], [], []
    for scene in scenes:
        driving = ~scene["car_parked"]
        v = scene["car_speed"][:, driving]
        moving.append((v >= MOVING_SPEED).sum(axis=1))
        queueing.append((v < MOVING_SPEED).sum(axis=1))
        parked.append(np.full(len(v), int(scene["car_parked"].sum())))
        speeds.append(v[v >= MOVING_SPEED])
    speeds_all = np.concatenate(speeds) if speeds else np.zeros(0)
    return {
        "moving_per_frame": float(np.concatenate(moving).mean()),
        "queueing_per_frame": float(np.concatenate(queueing).mean()),
        "parked_per_frame": float(np.concatenate(parked).mean()),
        "mean_speed_of_moving_mps": float(speeds_all.mean()) if len(speeds_all) else 0.0,
    }


def layer_cell_m(cell: float, stride: int | None = None) -> float:
    """Metres per collaboration-layer cell: the grid cell times the default encoder's stride."""
    if stride is None:
        from latcoop.core.presets import preset

        stride = int(preset("encoder", "bev_unet")["stride"])
    return cell * stride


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


def measure_config(cfg_data: Any, split: str = "test", tau: int = 5, speed_scenes: int = 2, stride: int | None = None) -> dict:
    """All measurements of a data config (DictConfig or dict with the synthetic world's keys).

    Cars are counted at the dataset's sample frames (t >= max_tau + history - 1), where the egos are
    evaluated; ``stride`` is the collaboration layer's (default: the default encoder's).
    """
    args = dict(_plain(cfg_data))
    args.pop("name", None)
    dm = SyntheticDataModule(channel=IdealChannel(), **args)
    started = time.perf_counter()
    dm.prepare_data()
    prepare_s = time.perf_counter() - started
    scenes = dm.load_split(split)
    first = dm.reach + dm.history - 1  # the first sample frame (an ideal channel: reach = data.max_tau)
    cell = layer_cell_m(dm.world.grid.cell, stride)
    taus = sorted({*TAUS, tau})
    moved = {str(t): displacement(scenes, t, cell) for t in taus}
    out = {
        "split": split,
        "scenes": len(scenes),
        "world_key": dm.world.key(),
        "prepare_data_s": prepare_s,
        "sample_frames_from_t": first,
        "visibility": visibility(scenes, dm.world.grid.range, first),
        "traffic": traffic_counts(scenes),
        "latency": moved[str(tau)],
        "displacement": moved,
        "disk": disk_use(dm),
    }
    if speed_scenes > 0:
        out["generation"] = speed(dm, speed_scenes)
    return out


def summary(result: dict) -> str:
    """One line: who sees the ground truth, and how far moving cars travel over tau."""
    vis, lat = result["visibility"], result["latency"]
    cells = f" = {lat['mean_displacement_cells']:.1f} cells" if "mean_displacement_cells" in lat else ""
    return (
        f"{vis['visible_cars_per_ego_frame']:.1f} visible cars per ego frame: seen by ego "
        f"{100 * vis['seen_by_ego']:.1f}% | only by neighbours {100 * vis['seen_only_by_neighbours']:.1f}% | "
        f"only by neighbours and moving {100 * vis['seen_only_by_neighbours_moving']:.1f}% | displacement over "
        f"tau={lat['tau']}: {lat['mean_displacement_m']:.2f} m{cells} (car length {lat['mean_car_length_m']:.2f} m)"
    )


def markdown(results: dict[str, dict]) -> str:
    """A table of the collaboration and latency statistics, one column per preset (or split)."""
    names = list(results)
    rows = [
        ("visible cars per ego frame", lambda r: f"{r['visibility']['visible_cars_per_ego_frame']:.1f}"),
        ("  of them moving / parked (the rest queue)", lambda r: f"{r['visibility']['visible_moving_per_ego_frame']:.1f} / {r['visibility']['visible_parked_per_ego_frame']:.1f}"),
        ("seen by the ego", lambda r: f"{100 * r['visibility']['seen_by_ego']:.1f} %"),
        ("seen only by neighbours", lambda r: f"{100 * r['visibility']['seen_only_by_neighbours']:.1f} %"),
        ("seen only by neighbours and moving", lambda r: f"{100 * r['visibility']['seen_only_by_neighbours_moving']:.1f} %"),
        ("cars in town per frame: moving / queueing / parked", lambda r: "{moving_per_frame:.1f} / {queueing_per_frame:.1f} / {parked_per_frame:.0f}".format(**r["traffic"])),
        ("mean speed of moving cars", lambda r: f"{r['traffic']['mean_speed_of_moving_mps']:.1f} m/s"),
    ]
    for tau in TAUS:
        rows.append((
            f"displacement over tau = {tau}: mean / median (m; layer cells)",
            lambda r, tau=tau: "{mean_displacement_m:.2f} / {median_displacement_m:.2f} m; {mean_displacement_cells:.2f} / {median_displacement_cells:.2f}".format(**r["displacement"][str(tau)]),
        ))
    rows.append(("mean car length", lambda r: f"{r['latency']['mean_car_length_m']:.2f} m"))
    lines = ["| | " + " | ".join(names) + " |", "|---|" + "---:|" * len(names)]
    lines += [f"| {label} | " + " | ".join(fmt(results[n]) for n in names) + " |" for label, fmt in rows]
    return "\n".join(lines) + "\n"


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
    parser.add_argument("--json", type=Path, default=None, help="also write the result to this JSON file (atomically)")
    opts = parser.parse_args(argv)
    result = measure(opts.preset, opts.split, opts.tau, opts.speed_scenes, opts.cache_dir)
    print(json.dumps(result, indent=2))
    print(summary(result))
    if opts.json:
        from latcoop.core.files import atomic_write_text

        atomic_write_text(opts.json, json.dumps(result, indent=2) + "\n")
        print(f"wrote {opts.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
