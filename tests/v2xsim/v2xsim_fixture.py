"""Test helper: WRITE a small V2X-Sim dataset in the coperception on-disk format from known boxes and points.

The writer follows today's ``create_data_det.py`` step by step, independently of latcoop's reader:

- each scene goes to the folder of its split list (``coperception/utils/v2x_sim_scene_split``;
  the default scenes 0, 1, 5 are train, val and test there): ``<root>/<split>/agent<a>/<scene>_<frame>/0.npy``
  holding ``np.save``-d dicts;
- an agent not in the scene gets ``np.save(path, 0)`` placeholders for 100 keyframes, whatever the
  scene's length (the tool's ``for num_sample in range(100)``);
- a keyframe whose agent sees no car is skipped: no folder, no file (``label is None``), listed in
  ``skip``;
- voxel indices ``floor(p / v) - floor(min / v)`` with the strict extent filter of ``voxelize_occupy``;
- ``trans_matrices`` slot k = agent k's LiDAR -> this LiDAR (zeros for agents not in the scene);
- boxes whose centre has ``max(|x|, |y|) <= range + 0.5`` (``obj_util``), as anchor regression
  targets in the release's box frame (x negated, heading turned about the x axis); anchors are
  allocated as ``generate_object_detection_gt`` does: every anchor whose centre lies within
  ``max(1, longer side / 5)`` of the box centre and overlaps it, to the box it overlaps most, plus
  each box's best anchor;
- one parked car has no LiDAR points (occluded) and one car stands over the RSU's origin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from helpers import box_polygon  # tests/foundation/helpers.py (on the path: tests/conftest.py)

ANCHORS = np.array([[2.0, 4.0, 0.0], [2.0, 4.0, math.pi / 2], [2.0, 4.0, -math.pi / 4], [3.0, 12.0, 0.0], [3.0, 12.0, math.pi / 2], [3.0, 12.0, -math.pi / 4]])


@dataclass
class FixtureGrid:
    range: float = 32.0
    cell: float = 1.0
    z_cells: int = 5
    z_cell: float = 1.0  # extents that are whole voxels, as the release's (-8/0.4, -3/0.4 - 0.5, 2/0.4)
    vehicle_z_min: float = -3.0  # the release: vehicles [-3, 2], the RSU [-8, -3] (sensor frame)
    rsu_z_min: float = -8.0

    @property
    def cells(self) -> int:
        return int(round(2 * self.range / self.cell))


@dataclass
class Fixture:
    """What was written: world poses [A, T, 3] (NaN where absent), world car boxes [T, N, 5], own car per agent."""

    root: Path
    grid: FixtureGrid
    agents: int
    poses: dict[int, np.ndarray] = field(default_factory=dict)  # scene -> [A, T, 3]
    boxes: dict[int, np.ndarray] = field(default_factory=dict)  # scene -> [T, N, 5]
    own_car: dict[int, int] = field(default_factory=dict)  # agent -> car index (vehicles)
    occupancy: dict[tuple[int, int, int], np.ndarray] = field(default_factory=dict)  # (scene, agent, t) -> [Z, H, W]
    skipped: set[tuple[int, int, int]] = field(default_factory=set)  # (scene, agent, t) without a file


def se2_matrix(pose, z: float = 0.0) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    m = np.eye(4)
    m[:2, :2] = [[c, -s], [s, c]]
    m[:3, 3] = [pose[0], pose[1], z]
    return m


def to_local(pose, xy: np.ndarray) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    d = xy - np.asarray(pose[:2])
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], 1)


def box_to_local(pose, box) -> np.ndarray:
    centre = to_local(pose, np.asarray(box[None, :2]))[0]
    yaw = (box[4] - pose[2] + math.pi) % (2 * math.pi) - math.pi
    return np.array([centre[0], centre[1], box[2], box[3], yaw])


PLACEHOLDER_FRAMES = 100  # create_data_det.py: placeholders for keyframes 0..99 of an absent agent
RSU_POSE = np.array([2.0, -5.0, 0.3])
POINTLESS_CAR = 4  # a parked car no LiDAR sees (it is in the ground truth, with no points)
CAR_AT_RSU = 5  # a car parked over the RSU's origin: the RSU's ground truth keeps it
# The tool's own split lists hold the fixture's default scenes: 0 is train, 1 val, 5 test.
TOOL_SPLITS = {"train": [0], "val": [1], "test": [5]}


def world(frames: int, scene: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Known motion: RSU (agent 0, static, rotated), vehicles 1 and 2 (cars 0 and 1), four more cars."""
    t = np.arange(frames, dtype=np.float64)
    shift = 3.0 * (scene % 4)
    cars = np.zeros((frames, 6, 5))
    cars[:, 0] = np.stack([-12 + 1.0 * t + shift, 0 * t - 2.0, 4.5 + 0 * t, 2.0 + 0 * t, 0 * t], 1)  # vehicle 1, east
    cars[:, 1] = np.stack([6 + 0 * t, -14 + 1.5 * t, 4.2 + 0 * t, 1.9 + 0 * t, math.pi / 2 + 0.05 * t], 1)  # vehicle 2, north, turning
    cars[:, 2] = np.stack([8 + 0 * t - shift, 9 + 0 * t, 4.8 + 0 * t, 2.1 + 0 * t, 0.4 + 0 * t], 1)  # parked
    cars[:, 3] = np.stack([-4 - 0.8 * t, 12 + 0 * t, 4.0 + 0 * t, 1.8 + 0 * t, math.pi + 0 * t], 1)  # west
    cars[:, POINTLESS_CAR] = [-14.0, 8.0, 4.4, 1.9, 0.2]  # parked, occluded: no points
    cars[:, CAR_AT_RSU] = [*RSU_POSE[:2], 4.5, 2.0, 0.3]  # parked under the RSU
    rsu = RSU_POSE
    poses = np.full((4, frames, 3), np.nan)
    poses[0] = rsu
    poses[1] = cars[:, 0, [0, 1, 4]]
    poses[2] = cars[:, 1, [0, 1, 4]]
    heights = np.array([5.0, 2.0, 2.0, 2.0])
    return cars, poses, heights


def car_points(box, heights=(0.6, 1.2), step: float = 0.4) -> np.ndarray:
    """World points [P, 3] filling a car's footprint (a LiDAR would see its surface)."""
    x, y, length, width, yaw = box
    u, v = np.meshgrid(np.arange(-length / 2 + 0.2, length / 2 - 0.1, step), np.arange(-width / 2 + 0.2, width / 2 - 0.1, step))
    u, v = u.ravel(), v.ravel()
    c, s = math.cos(yaw), math.sin(yaw)
    xy = np.stack([x + c * u - s * v, y + s * u + c * v], 1)
    return np.concatenate([np.column_stack([xy, np.full(len(xy), h)]) for h in heights])


def voxel_indices(points: np.ndarray, grid: FixtureGrid, z_min: float) -> np.ndarray:
    """The release's voxelize_occupy: strict extent filter, floor(p / v) - floor(min / v), unique."""
    size = np.array([grid.cell, grid.cell, grid.z_cell])
    lo = np.array([-grid.range, -grid.range, z_min])
    hi = np.array([grid.range, grid.range, z_min + grid.z_cells * grid.z_cell])
    keep = ((points > lo) & (points < hi)).all(1)
    idx = np.floor(points[keep] / size).astype(np.int64) - np.floor(lo / size).astype(np.int64)
    return np.unique(idx, axis=0).astype(np.int32)


def anchor_box(i: int, j: int, k: int, grid: FixtureGrid) -> np.ndarray:
    """Anchor (row i, column j, kind k) as (x, y, length, width, yaw): l along (sin a, cos a)."""
    w, length, a = ANCHORS[k]
    return np.array([-grid.range + (j + 0.5) * grid.cell, -grid.range + (i + 0.5) * grid.cell, length, w, math.atan2(math.cos(a), math.sin(a))])


def encode(box_f, i: int, j: int, k: int, grid: FixtureGrid) -> np.ndarray:
    """The release's (dx, dy, log dw, log dl, sin, cos) of a release-frame box at an anchor."""
    xf, yf, length, width, psi = box_f
    xa = -grid.range + (j + 0.5) * grid.cell
    ya = -grid.range + (i + 0.5) * grid.cell
    wa, la, a = ANCHORS[k]
    theta = math.pi / 2 - psi
    return np.array([(xa - xf) / width, (ya - yf) / length, math.log(wa / width), math.log(la / length), math.sin(theta - a), math.cos(theta - a)])


def box_targets(local_boxes: np.ndarray, grid: FixtureGrid) -> dict:
    """Release-format box targets of boxes given in the LiDAR frame (true orientation), with the
    anchors allocated as ``generate_object_detection_gt`` does (shapely IoU)."""
    n, kinds = grid.cells, len(ANCHORS)
    best_iou = np.zeros((n, n, kinds))
    owner = np.full((n, n, kinds), -1)
    best_rows = []
    mirrored = [np.array([-b[0], b[1], b[2], b[3], -b[4]]) for b in local_boxes]  # the release's box frame
    for b, box_f in enumerate(mirrored):
        poly = box_polygon(box_f)
        reach = max(1.0, max(box_f[2], box_f[3]) / 5.0)  # compute_overlaps_gen_gt's centre distance
        top = (-1.0, None)
        for i in range(n):
            y = -grid.range + (i + 0.5) * grid.cell
            if abs(y - box_f[1]) >= reach:
                continue
            for j in range(n):
                x = -grid.range + (j + 0.5) * grid.cell
                if math.hypot(x - box_f[0], y - box_f[1]) >= reach:
                    continue
                for k in range(kinds):
                    anchor = box_polygon(anchor_box(i, j, k, grid))
                    iou = poly.intersection(anchor).area / poly.union(anchor).area
                    if iou > top[0]:
                        top = (iou, (i, j, k))
                    if iou > 0 and iou > best_iou[i, j, k]:  # association_map: argmax over the boxes
                        owner[i, j, k], best_iou[i, j, k] = b, iou
        i, j, k = top[1]
        owner[i, j, k] = b  # the best anchor always (the tool forces it below the class threshold)
        best_rows.append([i, j, k, 1])
    alloc = owner > -1
    targets = np.array([encode(mirrored[owner[i, j, k]], i, j, k, grid) for i, j, k in zip(*np.nonzero(alloc), strict=True)]).reshape(-1, 1, 6)
    return {
        "allocation_mask": alloc,
        "reg_target_sparse": targets.astype(np.float64),
        "label_sparse": np.ones(len(targets), dtype=np.int8),
        "reg_loss_mask": alloc[..., None].copy(),
        "gt_max_iou": np.asarray(best_rows, dtype=np.int64).reshape(-1, 4),
    }


def in_release_range(local_boxes: np.ndarray, grid: FixtureGrid) -> np.ndarray:
    """obj_util's rule: a box is kept if max(|x|, |y|) of its centre is at most range + 0.5 m."""
    return np.abs(local_boxes[:, :2]).max(1) <= grid.range + 0.5


def write_v2xsim(
    root: Path,
    grid: FixtureGrid | None = None,
    scenes: dict[str, list[int]] | None = None,
    frames: int = 10,
    skip: tuple[tuple[int, int, int], ...] = ((0, 2, 6),),
    copies: dict[str, list[int]] | None = None,
) -> Fixture:
    """Write scenes (default: 0 in train/, 1 in val/, 5 in test/, as the tool's lists place them) of
    4 agent folders: the RSU, two vehicles and agent 3, absent (100 placeholders). ``skip`` lists
    (scene, agent, frame) keyframes the preprocessing dropped (no file, no folder). ``copies``:
    more scene ids per split whose files repeat the first written scene's (cheap, to lay out all
    100 scenes of the tool's lists)."""
    grid = grid or FixtureGrid()
    scenes = scenes or TOOL_SPLITS
    agents, slots = 4, 6
    fixture = Fixture(Path(root), grid, agents, own_car={1: 0, 2: 1}, skipped=set(skip))
    template: dict[tuple[int, int], object] = {}
    for split, ids in scenes.items():
        for scene in ids:
            cars, poses, heights = world(frames, scene)
            fixture.poses[scene], fixture.boxes[scene] = poses, cars
            for agent in range(agents):
                for t in range(PLACEHOLDER_FRAMES if agent not in IN_SCENE else frames):
                    if (scene, agent, t) in fixture.skipped:
                        continue
                    record = 0 if agent not in IN_SCENE else _record(fixture, scene, agent, t, cars[t], poses[:, t], heights, slots)
                    template.setdefault((agent, t), record)
                    _save(root / split / f"agent{agent}" / f"{scene}_{t}", record)
    for split, ids in (copies or {}).items():
        for scene in ids:
            for (agent, t), record in template.items():
                _save(root / split / f"agent{agent}" / f"{scene}_{t}", record)
    return fixture


IN_SCENE = (0, 1, 2)  # the RSU and the two vehicles; agent 3 is absent


def _save(folder: Path, record) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    np.save(folder / "0.npy", record, allow_pickle=not isinstance(record, int))


def tool_split_lists() -> dict[str, list[int]]:
    """The scene ids of coperception's split lists, as latcoop ships them (read independently here)."""
    import json

    import latcoop.data.v2xsim

    data = json.loads((Path(latcoop.data.v2xsim.__file__).parent / "scene_split.json").read_text())
    return {split: data[split] for split in ("train", "val", "test")}


def _record(fixture: Fixture, scene: int, agent: int, t: int, cars, poses, heights, slots) -> dict:
    grid = fixture.grid
    pose = poses[agent]
    own = fixture.own_car.get(agent, -1)
    points = np.concatenate([car_points(b) for c, b in enumerate(cars) if c not in (own, POINTLESS_CAR)])
    local = np.column_stack([to_local(pose, points[:, :2]), points[:, 2] - heights[agent]])
    z_min = grid.rsu_z_min if agent == 0 else grid.vehicle_z_min
    indices = voxel_indices(local, grid, z_min)
    occ = np.zeros((grid.z_cells, grid.cells, grid.cells), dtype=np.uint8)
    occ[indices[:, 2], indices[:, 1], indices[:, 0]] = 1
    fixture.occupancy[scene, agent, t] = occ
    trans = np.zeros((slots, 4, 4))
    me = se2_matrix(pose, heights[agent])
    for k in IN_SCENE:
        trans[k] = np.linalg.inv(me) @ se2_matrix(poses[k], heights[k])
    no_cross = np.concatenate([trans[1:], np.zeros((1, 4, 4))])
    local_boxes = np.array([box_to_local(pose, b) for b in cars])
    near = in_release_range(local_boxes, grid)
    record = {
        "voxel_indices_0": indices,
        "voxel_indices_teacher": indices,
        "voxel_indices_teacher_no_cross_road": indices,
        "trans_matrices": trans,
        "trans_matrices_no_cross_road": no_cross,
        "target_agent_id": agent,
        "num_sensor": len(IN_SCENE),
        "vis_occupy_indices": np.zeros((4, 0), dtype=np.uint8),
        "vis_free_indices": np.zeros((4, 0), dtype=np.uint8),
    }
    record.update(box_targets(local_boxes[near], grid))
    return record


# The adapter settings that fit ``write_v2xsim``'s default fixture.
GRID = {"range": 32.0, "cell": 1.0, "z_cells": 5}
SCENES = TOOL_SPLITS
