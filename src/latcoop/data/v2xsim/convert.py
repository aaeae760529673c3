"""A V2X-Sim scene -> latcoop's scene dict (the schema of ``latcoop.data.world.scene``), cached.

Shared keys, read by ``SyntheticCollabDataset``:

- ``bev`` uint8 [A, T, Z*H*W/8] bit-packed occupancy per agent and frame (zeros where no file)
- ``agent_pose`` float32 [A, T, 3] each LiDAR frame in the scene's world frame, which is the RSU's
  LiDAR frame (the RSU is static, so poses at different keyframes can be composed through it)
- ``agent_car`` int64 [A]: the agent index for vehicles in the scene, -1 for the RSU and for
  absent agents (so only present vehicles are egos)
- ``car_boxes`` [T, 0, 5] and ``counts`` [A, T, 0]: empty, since V2X-Sim has no box identities
  shared across agents; ground truth comes per agent instead:

V2X-Sim keys, read by ``V2XSimCollabDataset``:

- ``present`` bool [A, T]: the agent has a real file at that keyframe
- ``agent_boxes`` float32 [A, T, M, 5] cars in each agent's own LiDAR frame; ``agent_box_mask`` [A, T, M]

The converted scene is cached once per (data files, settings): ``meta.npz`` (verified with the
synthetic cache's checksum) and an uncompressed ``bev.npy`` that is memory-mapped, so the full
dataset (tens of GB of grids) never has to sit in memory.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path

import numpy as np

from latcoop.core.errors import DataError
from latcoop.core.files import usual_mode
from latcoop.data.v2xsim.format import AgentFrame, drop_own_car, pose_from_matrix, read_agent_frame
from latcoop.data.v2xsim.layout import scene_files
from latcoop.data.world.cache import read_scene, save_scene
from latcoop.data.world.config import GridConfig
from latcoop.data.world.voxels import pack

FORMAT_VERSION = 1


def convert_scene(
    root: Path,
    split_dir: str,
    scene: int,
    agents: int,
    rsu_agent: int,
    grid: GridConfig,
    anchors: np.ndarray,
    boxes_mirrored: bool = True,
    own_car: bool = False,
) -> dict[str, np.ndarray]:
    """Read every file of one scene and build its scene dict.

    ``own_car=False`` drops each vehicle's own box (the box whose footprint holds its sensor); the
    RSU keeps every box, as the release does (a car parked over the RSU's origin is a real car).
    """
    files = scene_files(root, split_dir, agents, scene)
    frames = 1 + max(max(f) for f in files if f)
    n, z = grid.cells, grid.z_cells
    bev = np.zeros((agents, frames, (z * n * n + 7) // 8), dtype=np.uint8)
    pose = np.zeros((agents, frames, 3), dtype=np.float32)
    present = np.zeros((agents, frames), dtype=bool)
    boxes: dict[tuple[int, int], np.ndarray] = {}
    for agent, by_frame in enumerate(files):  # file reading: one file at a time
        for t, path in sorted(by_frame.items()):
            record = read_agent_frame(path, grid, anchors, boxes_mirrored)
            if record is None:
                continue
            _check(record, path, agent, agents, rsu_agent)
            occupancy = np.zeros((z, n, n), dtype=np.uint8)
            occupancy[record.voxels[:, 2], record.voxels[:, 1], record.voxels[:, 0]] = 1  # W is x, H is y
            bev[agent, t] = pack(occupancy)
            # Pose in the RSU frame: the inverse of "RSU -> this agent" from this agent's own file.
            pose[agent, t] = pose_from_matrix(np.linalg.inv(record.transforms[rsu_agent]))
            present[agent, t] = True
            boxes[agent, t] = record.boxes if own_car or agent == rsu_agent else drop_own_car(record.boxes)
    if not present.any():
        raise DataError(f"Scene {scene} under '{root / split_dir}' has only placeholder files: no agent is in it.")
    most = max([len(b) for b in boxes.values()] + [1])
    agent_boxes = np.zeros((agents, frames, most, 5), dtype=np.float32)
    box_mask = np.zeros((agents, frames, most), dtype=bool)
    for (agent, t), b in boxes.items():
        agent_boxes[agent, t, : len(b)] = b
        box_mask[agent, t, : len(b)] = True
    in_scene = present.any(axis=1)
    car = np.where(in_scene & (np.arange(agents) != rsu_agent), np.arange(agents), -1).astype(np.int64)
    return {
        "bev": bev,
        "agent_pose": pose,
        "agent_car": car,
        "car_boxes": np.zeros((frames, 0, 5), dtype=np.float32),
        "counts": np.zeros((agents, frames, 0), dtype=np.uint16),
        "present": present,
        "agent_boxes": agent_boxes,
        "agent_box_mask": box_mask,
        "scene_id": np.array(scene, dtype=np.int64),
    }


def _check(record: AgentFrame, path: Path, agent: int, agents: int, rsu_agent: int) -> None:
    if record.agent_id != agent:
        raise DataError(
            f"V2X-Sim file '{path}' belongs to agent {record.agent_id} (target_agent_id) but lies in the folder of "
            f"agent {agent}. The agent folders are mixed up; re-create or move them."
        )
    if record.transforms.shape[0] < agents:
        raise DataError(
            f"V2X-Sim file '{path}' has trans_matrices for {record.transforms.shape[0]} agents but data.agents={agents}. "
            "Lower data.agents to the number of agent folders the data has."
        )
    rsu = record.transforms[rsu_agent]
    if abs(np.linalg.det(rsu)) < 1e-6:
        raise DataError(
            f"V2X-Sim file '{path}': trans_matrices[{rsu_agent}] (the RSU, data.rsu_agent) is not a rigid transform "
            f"(all zeros: no RSU in this scene). latcoop places every agent in the static RSU's frame to relate "
            "keyframes at different times, so every scene needs the RSU."
        )


# -- the conversion cache ------------------------------------------------------------------------
def cache_key(root: Path, split_dir: str, scene: int, settings: dict) -> str:
    """Hash of the settings and of every source file's name, size and modification time."""
    digest = hashlib.sha256(json.dumps({"format": FORMAT_VERSION, "root": str(root.resolve()), "split": split_dir, "scene": scene, **settings}, sort_keys=True, default=str).encode())
    for folder in sorted((root / split_dir).glob("agent*")):
        for frame in sorted(folder.glob(f"{scene}_*")):
            file = frame / "0.npy"
            if file.is_file():
                stat = file.stat()
                digest.update(f"{file.relative_to(root)}|{stat.st_size}|{stat.st_mtime_ns}".encode())
    return digest.hexdigest()[:16]


def cached_scene(cache: Path, key: str) -> dict[str, np.ndarray] | None:
    """The cached scene for ``key`` (``bev`` memory-mapped), or None if absent or invalid."""
    folder = cache / key
    meta_path, bev_path = folder / "meta.npz", folder / "bev.npy"
    if not (meta_path.is_file() and bev_path.is_file()):
        return None
    try:
        scene = read_scene(meta_path, key)
        bev = np.load(bev_path, mmap_mode="r")
    except (DataError, OSError, ValueError):
        return None
    if list(bev.shape) != scene.pop("bev_shape").tolist():
        return None
    scene["bev"] = bev
    return scene


def store_scene(cache: Path, key: str, scene: dict[str, np.ndarray]) -> None:
    """Write ``bev.npy`` atomically, then ``meta.npz`` (written last, so it marks a complete entry)."""
    folder = cache / key
    folder.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".bev-", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            np.save(handle, np.ascontiguousarray(scene["bev"]))
        usual_mode(tmp)
        os.replace(tmp, folder / "bev.npy")
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    meta = {k: v for k, v in scene.items() if k != "bev"}
    meta["bev_shape"] = np.array(scene["bev"].shape, dtype=np.int64)
    save_scene(folder / "meta.npz", meta, key)
