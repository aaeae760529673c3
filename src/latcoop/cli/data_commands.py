"""What the CLI's ``latcoop data ...`` calls: fill the scene cache, draw a scene.

Both take the ``data`` config (a DictConfig or a plain dict with the synthetic world's keys).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Optional

import numpy as np
import torch

from latcoop.core.errors import ConfigError
from latcoop.core.files import atomic_write, writable_folder
from latcoop.data.groundtruth import ground_truth
from latcoop.data.synthetic.datamodule import SyntheticDataModule
from latcoop.data.world.boxes import corners, relative_pose
from latcoop.data.world.config import _plain
from latcoop.data.world.scene import sweep
from latcoop.data.world.voxels import unpack
from latcoop.latency.channel import IdealChannel
from latcoop.latency.frames import FRAME_S


def _module(cfg_data: Any) -> SyntheticDataModule:
    args = dict(_plain(cfg_data))
    name = args.pop("name", "synthetic")
    if name != "synthetic":
        raise ConfigError(f"'latcoop data' works on the synthetic world (data.name=synthetic), not data.name={name}.")
    return SyntheticDataModule(channel=IdealChannel(), **args)


def generate(cfg_data: Any) -> list[Path]:
    """Fill the cache with every scene of every split (progress bar); returns the scene files."""
    return _module(cfg_data).prepare_data()


IMAGE_SUFFIXES = (".png", ".pdf", ".svg", ".jpg")


def show(cfg_data: Any, out: Path, scene: int = 0, t: Optional[int] = None, tau: int = 5, split: str = "test") -> Path:
    """Write a PNG of one scene at frame ``t`` (default: the last): the town with every agent's
    points and the ground truth; the ego's (agent 0) grid with its nearest neighbour's view at t
    warped in; and the same with that neighbour's view delayed by ``tau`` frames."""
    out = Path(out)
    if not out.suffix:
        out = out.with_suffix(".png")  # what matplotlib would write, said in the "wrote" line
    if out.suffix.lower() not in IMAGE_SUFFIXES:
        raise ConfigError(f"out={out}: a picture is written as {', '.join(IMAGE_SUFFIXES)}; name the file with one of them.")
    writable_folder(out.parent, "out")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon as Patch

    from latcoop.geometry.warp import warp_to_ego

    dm = _module(cfg_data)
    seed, count = dm.plan.get(split, (None, 0))
    if not 0 <= scene < count:
        raise ConfigError(f"Scene {scene} does not exist: the {split} split has {count} scenes (0..{count - 1}).")
    data = dm.load_split(split)[scene]
    world, grid = dm.world, dm.world.grid
    t = world.frames - 1 if t is None else int(t)
    if not tau <= t < world.frames:
        raise ConfigError(f"Frame t={t} must lie in [{tau}, {world.frames - 1}] to show a delay of tau={tau} frames.")
    poses = data["agent_pose"]
    ego = 0
    others = [a for a in range(poses.shape[0]) if a != ego]
    nb = min(others, key=lambda a: float(np.linalg.norm(poses[a, t, :2] - poses[ego, t, :2])))

    fig, axes = plt.subplots(1, 3, figsize=(18, 6.4))
    # 1. the town, all agents' points, ground truth (world frame)
    ax = axes[0]
    for b in data["buildings"]:
        ax.add_patch(Patch(corners(b[:5]), closed=True, color="0.75", zorder=1))
    colours = plt.cm.tab10(np.arange(poses.shape[0]))
    for a in range(poses.shape[0]):
        pts = sweep(data, world, a, t).points
        pts = pts[pts[:, 2] > grid.z_min]
        ax.scatter(pts[::2, 0], pts[::2, 1], s=0.6, color=colours[a], zorder=2)
        label = "RSU" if data["agent_car"][a] < 0 else f"vehicle {a}"
        ax.plot(*poses[a, t, :2], marker="*", ms=14, color=colours[a], mec="k", zorder=4, label=label)
    seen = data["counts"][:, t].sum(0) >= 1
    for c, box in enumerate(data["car_boxes"][t]):
        style = dict(fill=False, lw=1.0, zorder=3, ec="k" if data["car_parked"][c] else "tab:green", ls="-" if seen[c] else ":")
        ax.add_patch(Patch(corners(box), closed=True, **style))
    square = corners(np.array([*poses[ego, t, :2], 2 * grid.range, 2 * grid.range, poses[ego, t, 2]]))
    ax.add_patch(Patch(square, closed=True, fill=False, ec=colours[ego], lw=1.5, ls="--"))
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.legend(loc="upper right", fontsize=7)
    ax.set_title(f"{split} scene {scene}, t={t}: every agent's points; dotted: cars seen by nobody", fontsize=9)

    # 2./3. the ego's grid with the neighbour's view at t, and delayed to t - tau
    ego_bev = unpack(data["bev"][ego, t], grid).max(0).astype(np.float32)
    boxes, mask = ground_truth(data, np.array([ego]), np.array([t]), grid.range, "all")
    for ax, delay in ((axes[1], 0), (axes[2], tau)):
        frame = t - delay
        nb_bev = torch.from_numpy(unpack(data["bev"][nb, frame], grid).max(0).astype(np.float32))[None, None]
        pose = torch.from_numpy(relative_pose(poses[nb, frame].astype(np.float64), poses[ego, t].astype(np.float64)))
        warped = warp_to_ego(nb_bev, pose[None].float(), grid.range, mode="nearest")[0, 0].numpy()
        image = np.ones((*ego_bev.shape, 3))
        image[warped > 0] = (0.95, 0.45, 0.1)
        image[ego_bev > 0] = (0.1, 0.1, 0.1)
        ax.imshow(image, origin="lower", extent=[-grid.range, grid.range, -grid.range, grid.range])
        for box in boxes[0][mask[0]]:
            ax.add_patch(Patch(corners(box), closed=True, fill=False, ec="tab:green", lw=1.2))
        ax.set_xlim(-grid.range, grid.range)
        ax.set_ylim(-grid.range, grid.range)
        when = "at t (no latency)" if delay == 0 else f"delayed by tau={delay} ({delay * FRAME_S:.1f} s)"
        ax.set_title(f"ego (black), agent {nb} {when} (orange), GT at t (green)", fontsize=9)
        ax.set_xlabel("x (m, ego frame)")
        ax.set_ylabel("y (m)")
    moving = ~data["car_parked"]
    shift = np.linalg.norm(data["car_boxes"][t, moving, :2] - data["car_boxes"][t - tau, moving, :2], axis=-1).mean()
    fig.suptitle(f"Moving cars travel {shift:.1f} m on average in tau={tau} frames: the delayed view puts them in the wrong place")
    fig.tight_layout()
    atomic_write(out, lambda tmp: fig.savefig(tmp, format=out.suffix[1:].lower(), dpi=110))
    plt.close(fig)
    if not math.isfinite(float(shift)):  # pragma: no cover - a scene always has moving cars
        raise ConfigError("The scene has no moving cars to show.")
    return out
