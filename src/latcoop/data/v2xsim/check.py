"""``latcoop data check data=v2xsim data.root=...``: the one-minute check of a user's real files.

Two assumptions of the adapter decide whether training on V2X-Sim means anything, and both fail
silently (a low AP, no error): that the release stores boxes mirrored in x (``boxes_mirrored``),
and that ``trans_matrices`` slot j maps agent j's LiDAR frame into this agent's. The check reads
one keyframe straight from the files (no cache), scores each choice and draws it:

- **box fit**: of the grid cells inside the boxes, the share that are occupied, with the mirror
  undone and not (cars are solid to a LiDAR; a wrong mirror puts boxes on empty road);
- **grid overlay**: of a neighbour's occupied cells, moved into this agent's grid through its
  matrix (as documented, and inverted), the share that land on an occupied cell (within one cell).

The choice with the higher score fits the data; the PNG shows all four.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from latcoop.core.errors import ConfigError, DataError
from latcoop.data.v2xsim.format import AgentFrame, drop_own_car, read_agent_frame
from latcoop.data.v2xsim.layout import check_root, scene_files
from latcoop.data.world.boxes import corners, points_in_boxes
from latcoop.data.world.config import GridConfig


@dataclass
class CheckResult:
    """Scores in [0, 1] (higher fits better) and where the frame came from."""

    path: Path  # the ego's file
    neighbour_path: Path
    box_fit: dict[bool, float]  # boxes_mirrored -> share of box cells that are occupied
    overlay: dict[str, float]  # "as documented" / "inverted" -> share of moved cells on occupied cells
    image: Path

    def lines(self) -> list[str]:
        mirrored = max(self.box_fit, key=self.box_fit.get)
        direction = max(self.overlay, key=self.overlay.get)
        return [
            f"frame: {self.path} (neighbour {self.neighbour_path})",
            f"box fit, share of box cells occupied: boxes_mirrored=true {self.box_fit[True]:.2f}, "
            f"boxes_mirrored=false {self.box_fit[False]:.2f} -> data.boxes_mirrored={str(mirrored).lower()} fits",
            f"grid overlay, neighbour cells on occupied cells: trans_matrices {self.overlay['as documented']:.2f} "
            f"(as latcoop reads them), inverted {self.overlay['inverted']:.2f} -> "
            + ("the matrices fit latcoop's reading" if direction == "as documented" else "the matrices look inverted: these files do not fit the adapter"),
            f"picture: {self.image}",
        ]


def occupancy_bev(frame: AgentFrame, grid: GridConfig) -> np.ndarray:
    """Bird's-eye occupancy [H, W] (rows y, columns x) of one file's voxels."""
    bev = np.zeros((grid.cells, grid.cells), dtype=bool)
    bev[frame.voxels[:, 1], frame.voxels[:, 0]] = True
    return bev


def cell_centres(grid: GridConfig) -> np.ndarray:
    """[H, W, 2] (x, y) of every cell centre."""
    c = -grid.range + (np.arange(grid.cells) + 0.5) * grid.cell
    xs, ys = np.meshgrid(c, c)
    return np.stack([xs, ys], -1)


def box_fit(boxes: np.ndarray, bev: np.ndarray, grid: GridConfig) -> float:
    """Share of the cells inside the boxes that are occupied (NaN without boxes)."""
    inside = points_in_boxes(cell_centres(grid).reshape(-1, 2), boxes).any(0) if len(boxes) else np.zeros(0, bool)
    return float(bev.reshape(-1)[inside].mean()) if inside.any() else float("nan")


def overlay_score(ego_bev: np.ndarray, neighbour_bev: np.ndarray, matrix: np.ndarray, grid: GridConfig) -> float:
    """Share of the neighbour's occupied cells, moved by ``matrix`` (neighbour -> ego), that land
    within one cell of an occupied ego cell (only cells that land inside the ego's grid count)."""
    rows, cols = np.nonzero(neighbour_bev)
    xy = cell_centres(grid)[rows, cols]
    moved = xy @ matrix[:2, :2].T + matrix[:2, 3]
    col = np.floor((moved[:, 0] + grid.range) / grid.cell).astype(np.int64)
    row = np.floor((moved[:, 1] + grid.range) / grid.cell).astype(np.int64)
    inside = (col >= 0) & (col < grid.cells) & (row >= 0) & (row < grid.cells)
    if not inside.any():
        return 0.0
    # one cell of tolerance for the resampling (padded, so the grid's edges do not wrap around)
    padded = np.pad(ego_bev, 1)
    near = ego_bev | padded[:-2, 1:-1] | padded[2:, 1:-1] | padded[1:-1, :-2] | padded[1:-1, 2:]
    return float(near[row[inside], col[inside]].mean())


def _first_pair(root: Path, split_dir: str, scene: int, agents: int, rsu_agent: int, grid: GridConfig, anchors: np.ndarray):
    """(ego, neighbour, keyframe, ego path, neighbour path, ego frame, neighbour frame) of the first
    keyframe where a vehicle with boxes and another agent both have real files (not placeholders)."""
    files = scene_files(root, split_dir, agents, scene)
    read: dict[tuple[int, int], AgentFrame | None] = {}

    def frame(agent: int, t: int) -> AgentFrame | None:
        if (agent, t) not in read:
            read[agent, t] = read_agent_frame(files[agent][t], grid, anchors, boxes_mirrored=True) if t in files[agent] else None
        return read[agent, t]

    for t in sorted({t for f in files for t in f}):
        for ego in range(agents):
            if ego == rsu_agent or frame(ego, t) is None or len(frame(ego, t).boxes) == 0:
                continue
            for other in range(agents):
                if other != ego and frame(other, t) is not None:
                    return ego, other, t, files[ego][t], files[other][t], frame(ego, t), frame(other, t)
    raise DataError(
        f"Scene {scene} under '{root / split_dir}' has no keyframe where a vehicle with cars in view and another "
        "agent both have real files (not placeholders); pick another scene with data.scenes."
    )


def check(cfg_data, out: Path, split: str = "train", scene: int | None = None) -> CheckResult:
    """Score and draw both assumptions on one keyframe of ``scene`` (default: the split's first);
    ``cfg_data`` is the ``data=v2xsim`` config. Writes the PNG ``out``."""
    from latcoop.data.v2xsim.datamodule import V2XSimDataModule
    from latcoop.data.world.config import _plain
    from latcoop.latency.channel.ideal import IdealChannel

    args = dict(_plain(cfg_data))
    name = args.pop("name", None)
    if name != "v2xsim":
        raise ConfigError(f"'latcoop data check' checks V2X-Sim files (data=v2xsim data.root=...), not data.name={name}.")
    dm = V2XSimDataModule(IdealChannel(), **args)
    if split not in dm.scenes:
        raise ConfigError(f"split={split} is not a split; use one of {', '.join(dm.scenes)}.")
    scene = dm.scenes[split][0] if scene is None else int(scene)
    grid, anchors = dm.grid, dm.anchors
    root, split_dir, agents, rsu_agent = check_root(dm.root), dm.split_dirs[split], dm.agents, dm.rsu_agent
    found = _first_pair(root, split_dir, scene, agents, rsu_agent, grid, anchors)
    ego, other, t, ego_path, other_path, ego_frame, other_frame = found
    unmirrored = read_agent_frame(ego_path, grid, anchors, boxes_mirrored=False)
    ego_bev, other_bev = occupancy_bev(ego_frame, grid), occupancy_bev(other_frame, grid)
    # the own car (at the origin either way) has no points of its own LiDAR: leave it out of both
    boxes = {True: drop_own_car(ego_frame.boxes), False: drop_own_car(unmirrored.boxes)}
    fits = {mirrored: box_fit(b, ego_bev, grid) for mirrored, b in boxes.items()}
    matrix = ego_frame.transforms[other]
    if abs(np.linalg.det(matrix[:3, :3])) < 1e-6:
        raise DataError(f"V2X-Sim file '{ego_path}': trans_matrices[{other}] is all zeros although agent {other} has a file at that keyframe.")
    matrices = {"as documented": matrix, "inverted": np.linalg.inv(matrix)}
    overlay = {name: overlay_score(ego_bev, other_bev, m, grid) for name, m in matrices.items()}
    image = _draw(out, grid, ego_bev, other_bev, boxes, fits, matrices, overlay, (scene, t, ego, other))
    return CheckResult(ego_path, other_path, fits, overlay, image)


def _draw(out, grid, ego_bev, other_bev, boxes, fits, matrices, overlay, where) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon as Patch

    from latcoop.core.files import save_figure

    scene, t, ego, other = where
    extent = [-grid.range, grid.range, -grid.range, grid.range]
    fig, axes = plt.subplots(2, 2, figsize=(11, 11))
    for ax, mirrored in zip(axes[0], (True, False), strict=True):
        ax.imshow(ego_bev, origin="lower", extent=extent, cmap="Greys")
        for box in boxes[mirrored]:
            ax.add_patch(Patch(corners(box), closed=True, fill=False, ec="tab:red", lw=1.0))
        ax.set_title(f"boxes_mirrored={str(mirrored).lower()}: {fits[mirrored]:.2f} of box cells occupied", fontsize=10)
    rows, cols = np.nonzero(other_bev)
    xy = cell_centres(grid)[rows, cols]
    for ax, name in zip(axes[1], ("as documented", "inverted"), strict=True):
        m = matrices[name]
        moved = xy @ m[:2, :2].T + m[:2, 3]
        ax.imshow(ego_bev, origin="lower", extent=extent, cmap="Greys")
        ax.scatter(moved[:, 0], moved[:, 1], s=0.3, color="tab:orange")
        ax.set_xlim(-grid.range, grid.range)
        ax.set_ylim(-grid.range, grid.range)
        ax.set_title(f"agent {other} moved by trans_matrices[{other}] {name}: {overlay[name]:.2f} on occupied cells", fontsize=10)
    for ax in axes.ravel():
        ax.set_xlabel(f"x (m, agent {ego}'s LiDAR frame)")
        ax.set_ylabel("y (m)")
    fig.suptitle(f"V2X-Sim check: scene {scene}, keyframe {t}, agent {ego} (black: its occupied cells)")
    fig.tight_layout()
    return save_figure(fig, Path(out))
