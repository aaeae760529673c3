"""One file of the coperception-preprocessed V2X-Sim detection data, read and checked.

``create_data_det.py`` (coperception, tools/det) writes one ``np.save``-d pickled dict per agent
and keyframe, ``<split>/agent<a>/<scene>_<frame>/0.npy``, or the integer ``0`` as a placeholder
when the agent is not in the scene. The keys this reader uses (see docs/datasets.md):

- ``voxel_indices_0`` int [P, 3]: occupied voxels (ix, iy, iz) of the agent's own sweep, from
  ``floor(p / voxel) - floor(extent_min / voxel)`` (coperception ``voxelize_occupy``): ix counts
  x, iy counts y, in the agent's LiDAR frame.
- ``trans_matrices`` float [6, 4, 4]: slot k maps points of agent k's LiDAR frame into this agent's
  LiDAR frame at the same keyframe (zeros for agents not in the scene).
- ``target_agent_id`` (this agent's id) and ``num_sensor`` (agents in the scene).
- boxes, stored as anchor regression targets: ``allocation_mask`` bool [H, W, K] (H rows = y,
  W columns = x), ``reg_target_sparse`` [allocated, pred_len, 6] = (dx, dy, log dw, log dl,
  sin, cos) relative to the anchor, and ``gt_max_iou`` int [N, 4] = (row, col, anchor, class) of
  the best anchor of each ground-truth box. Decoding them gives each box in the *release's box
  frame*, which is the LiDAR frame mirrored in x (the release negates box x and turns the box
  about the x axis, ``nuscenes_pc_util.get_instance_boxes_multisweep_sample_data``; its loader
  mirrors the grid back with ``np.rot90(grid, 3)``). ``boxes_mirrored=True`` undoes that mirror
  so boxes land on their points in our (x, y) convention.
"""

from __future__ import annotations

import pickle
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from latcoop.core.errors import DataError
from latcoop.core.safe_npy import load_npy
from latcoop.data.world.boxes import points_in_boxes, wrap
from latcoop.data.world.config import GridConfig

# The release's binary-detection anchors (w, l, angle): w along x and l along y at angle 0, the
# box turned clockwise by angle (coperception Config.anchor_size, binary=True).
RELEASE_ANCHORS = (
    (2.0, 4.0, 0.0),
    (2.0, 4.0, np.pi / 2),
    (2.0, 4.0, -np.pi / 4),
    (3.0, 12.0, 0.0),
    (3.0, 12.0, np.pi / 2),
    (3.0, 12.0, -np.pi / 4),
)
CAR_CLASS = 1  # coperception class_map: vehicle.car / vehicle.emergency.police
REQUIRED_KEYS = (
    "voxel_indices_0",
    "trans_matrices",
    "target_agent_id",
    "num_sensor",
    "allocation_mask",
    "reg_target_sparse",
    "gt_max_iou",
)
EXPECTED = (
    "a NumPy .npy file written by coperception's create_data_det.py: a pickled dict with keys "
    + ", ".join(REQUIRED_KEYS)
    + " (or the integer 0 as the placeholder of an agent that is not in the scene)"
)


@dataclass
class AgentFrame:
    """What latcoop keeps of one agent's file.

    Attributes:
        voxels: int64 [P, 3] occupied (ix, iy, iz).
        transforms: float64 [S, 4, 4] agent k's LiDAR frame -> this agent's LiDAR frame.
        boxes: float64 [N, 5] cars (x, y, length, width, yaw) in this agent's LiDAR frame.
        agent_id: ``target_agent_id``.
        num_sensor: agents in the scene.
    """

    voxels: np.ndarray
    transforms: np.ndarray
    boxes: np.ndarray
    agent_id: int
    num_sensor: int


def load_record(path: Path) -> dict | None:
    """The pickled dict of ``path``, or None for a placeholder; DataError for anything else."""
    try:
        raw = load_npy(path)  # a pickled dict, read without running code from the file
    except (OSError, ValueError, EOFError, pickle.UnpicklingError, zipfile.BadZipFile, AttributeError, ImportError) as err:
        raise DataError(
            f"V2X-Sim file '{path}' cannot be read ({type(err).__name__}: {err}); it is truncated or not "
            f"in the expected format. Expected {EXPECTED}. Re-extract or re-create that file."
        ) from err
    if isinstance(raw, np.ndarray) and raw.shape == () and raw.dtype != object:
        if raw.item() == 0:
            return None
    value = raw.item() if isinstance(raw, np.ndarray) and raw.shape == () and raw.dtype == object else raw
    if not isinstance(value, dict):
        raise DataError(
            f"V2X-Sim file '{path}' holds {type(value).__name__} {getattr(value, 'shape', '')}, not a dict. "
            f"Expected {EXPECTED}."
        )
    missing = [k for k in REQUIRED_KEYS if k not in value]
    if missing:
        raise DataError(
            f"V2X-Sim file '{path}' lacks the key(s) {', '.join(missing)}. Expected {EXPECTED}. "
            "Files from another task (segmentation, tracking) or another tool do not fit."
        )
    return value


def read_agent_frame(
    path: Path,
    grid: GridConfig,
    anchors: np.ndarray,
    boxes_mirrored: bool = True,
) -> AgentFrame | None:
    """Read, check and convert one file (None for a placeholder)."""
    record = load_record(path)
    if record is None:
        return None
    n, z = grid.cells, grid.z_cells
    voxels = np.asarray(record["voxel_indices_0"])
    if voxels.ndim != 2 or voxels.shape[1] != 3 or not np.issubdtype(voxels.dtype, np.integer):
        raise DataError(f"V2X-Sim file '{path}': voxel_indices_0 must be integer [P, 3], got {voxels.dtype} {list(voxels.shape)}.")
    voxels = voxels.astype(np.int64)
    bound = np.array([n, n, z])
    if len(voxels) and ((voxels < 0).any() or (voxels >= bound).any()):
        raise DataError(
            f"V2X-Sim file '{path}': voxel indices reach {voxels.max(0).tolist()} but data.grid is {n} x {n} x {z} "
            f"(range {grid.range} m, cell {grid.cell} m, z_cells {z}). Set data.grid to the grid the data was made "
            "with (the release: range 32, cell 0.25, z_cells 13)."
        )
    transforms = np.asarray(record["trans_matrices"], dtype=np.float64)
    if transforms.ndim != 3 or transforms.shape[1:] != (4, 4):
        raise DataError(f"V2X-Sim file '{path}': trans_matrices must be [agents, 4, 4], got {list(transforms.shape)}.")
    boxes = decode_boxes(record, path, grid, anchors)
    if boxes_mirrored:
        boxes[:, 0] = -boxes[:, 0]
        boxes[:, 4] = wrap(-boxes[:, 4])
    return AgentFrame(voxels, transforms, boxes, int(record["target_agent_id"]), int(record["num_sensor"]))


def decode_boxes(record: dict, path: Path, grid: GridConfig, anchors: np.ndarray) -> np.ndarray:
    """Cars [N, 5] (x, y, length, width, yaw) in the release's box frame, decoded at ``gt_max_iou``."""
    best = np.asarray(record["gt_max_iou"])
    if best.size == 0:
        return np.zeros((0, 5))
    best = best.reshape(-1, best.shape[-1]).astype(np.int64)
    allocation = np.asarray(record["allocation_mask"]).astype(bool)
    targets = np.asarray(record["reg_target_sparse"], dtype=np.float64)
    n, k = grid.cells, len(anchors)
    if best.shape[1] != 4 or allocation.shape != (n, n, k):
        raise DataError(
            f"V2X-Sim file '{path}': gt_max_iou must be [N, 4] and allocation_mask [{n}, {n}, {k}] (grid x anchors); "
            f"got {list(best.shape)} and {list(allocation.shape)}. Check data.grid and data.anchors."
        )
    targets = targets.reshape(len(targets), -1, 6)[:, 0] if targets.size else np.zeros((0, 6))
    if len(targets) != int(allocation.sum()):
        raise DataError(
            f"V2X-Sim file '{path}': reg_target_sparse has {len(targets)} rows but allocation_mask marks "
            f"{int(allocation.sum())} anchors; the file is inconsistent."
        )
    best = best[best[:, 3] == CAR_CLASS]
    row, col, kind = best[:, 0], best[:, 1], best[:, 2]
    if ((row < 0) | (row >= n) | (col < 0) | (col >= n) | (kind < 0) | (kind >= k)).any():
        raise DataError(f"V2X-Sim file '{path}': gt_max_iou indexes outside the {n} x {n} x {k} anchor grid.")
    flat = np.ravel_multi_index((row, col, kind), allocation.shape)
    if not allocation.ravel()[flat].all():
        raise DataError(f"V2X-Sim file '{path}': a gt_max_iou anchor is not in allocation_mask; the file is inconsistent.")
    code = targets[np.cumsum(allocation.ravel())[flat] - 1]  # position among allocated anchors
    anchor_w, anchor_l, angle = anchors[kind, 0], anchors[kind, 1], anchors[kind, 2]
    centre_x = -grid.range + (col + 0.5) * grid.cell
    centre_y = -grid.range + (row + 0.5) * grid.cell
    width, length = anchor_w / np.exp(code[:, 2]), anchor_l / np.exp(code[:, 3])
    x, y = centre_x - width * code[:, 0], centre_y - length * code[:, 1]
    sin = np.sin(angle) * code[:, 5] + np.cos(angle) * code[:, 4]
    cos = np.cos(angle) * code[:, 5] - np.sin(angle) * code[:, 4]
    # The box's length axis points along (sin, cos) in the release's turned-clockwise convention.
    yaw = np.arctan2(cos, sin)
    return np.column_stack([x, y, length, width, yaw])


def pose_from_matrix(matrix: np.ndarray) -> np.ndarray:
    """SE(2) (x, y, yaw) [..., 3] of homogeneous transforms [..., 4, 4] (roll/pitch dropped)."""
    return np.stack([matrix[..., 0, 3], matrix[..., 1, 3], np.arctan2(matrix[..., 1, 0], matrix[..., 0, 0])], -1)


def drop_own_car(boxes: np.ndarray) -> np.ndarray:
    """Boxes [N, 5] whose footprint does not contain the sensor origin (the agent's own car)."""
    if len(boxes) == 0:
        return boxes
    return boxes[~points_in_boxes(np.zeros((1, 2)), boxes)[:, 0]]
