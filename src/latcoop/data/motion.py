"""Where the world moved: per-link masks of the cells a moving car covers, for motion-aware losses
and the compensators' skill metric.

For a link with latency tau, a car *moved* when its centre travelled at least ``MIN_MOVE`` metres
between t - tau and t. Its footprint at both times (dilated by ``MARGIN``) is where the stale and
the true current message differ because of motion; everything else differs only through the
sender's change of viewpoint and resampling, which no compensator can predict.
"""

from __future__ import annotations

import numpy as np

from latcoop.data.world.boxes import to_frame
from latcoop.data.world.config import GridConfig

MIN_MOVE = 0.5  # metres between t - tau and t
MARGIN = 0.5  # metres added around each footprint


def motion_mask(
    car_boxes: np.ndarray, t: int, tau: np.ndarray, ego_pose: np.ndarray, grid: GridConfig
) -> np.ndarray:
    """Bool [J, H, W] in the ego's grid at t: cells covered at t or t - tau_j by a car that moved.

    Args:
        car_boxes: [T, N, 5] world boxes (x, y, length, width, yaw) of every car of the scene.
        t: the ego's frame; tau: [J] latency of each link (0: nothing moved, an empty mask).
        ego_pose: (x, y, yaw) of the ego at t, in the world.
        grid: the BEV grid (cell centres: column = x, row = y, as ``voxels.occupancy``).
    """
    tau = np.asarray(tau, dtype=np.int64)
    n = grid.cells
    now = car_boxes[t].astype(np.float64)  # [N, 5]
    then = car_boxes[t - tau].astype(np.float64)  # [J, N, 5]
    moved = np.linalg.norm(then[..., :2] - now[None, :, :2], axis=-1) >= MIN_MOVE  # [J, N]
    mask = np.zeros((len(tau), n, n), dtype=bool)
    links, cars = np.nonzero(moved)
    if len(links) == 0:
        return mask
    pose = np.asarray(ego_pose, dtype=np.float64)
    boxes = to_frame(np.concatenate([np.broadcast_to(now, then.shape)[links, cars], then[links, cars]]), pose)
    owner = np.concatenate([links, links])
    near = (np.abs(boxes[:, :2]) <= grid.range + boxes[:, 2:3]).all(axis=1)  # others cannot reach the grid
    boxes, owner = boxes[near], owner[near]
    # test only a square window of cells around each footprint (a car spans a few metres)
    half = np.hypot(boxes[:, 2], boxes[:, 3]) / 2 + MARGIN  # [P] circumradius
    size = int(np.ceil(2 * half.max() / grid.cell)) + 2
    first = np.floor((boxes[:, :2] - half[:, None] + grid.range) / grid.cell).astype(np.int64)  # [P, 2] (col, row)
    offsets = np.arange(size)
    cols = first[:, 0, None, None] + offsets[None, None, :]  # [P, 1, S]
    rows = first[:, 1, None, None] + offsets[None, :, None]  # [P, S, 1]
    dx = (cols + 0.5) * grid.cell - grid.range - boxes[:, 0, None, None]
    dy = (rows + 0.5) * grid.cell - grid.range - boxes[:, 1, None, None]
    c, s = np.cos(boxes[:, 4])[:, None, None], np.sin(boxes[:, 4])[:, None, None]
    along, across = c * dx + s * dy, -s * dx + c * dy
    inside = (np.abs(along) <= boxes[:, 2, None, None] / 2 + MARGIN) & (
        np.abs(across) <= boxes[:, 3, None, None] / 2 + MARGIN
    )
    rows, cols = np.broadcast_to(rows, inside.shape), np.broadcast_to(cols, inside.shape)
    inside &= (rows >= 0) & (rows < n) & (cols >= 0) & (cols < n)
    p_idx = np.broadcast_to(np.arange(len(boxes))[:, None, None], inside.shape)
    mask[owner[p_idx[inside]], rows[inside], cols[inside]] = True
    return mask
