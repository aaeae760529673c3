"""Where the world moved: per-link masks of the cells a moving car covers, for motion-aware losses
and the compensators' skill metric.

Each function takes ``then`` [J, N, 5], the world boxes of every car when link j's newest received
frame was captured, and ``now`` [N, 5], every car at the ego's present (the same on a link without
latency; with sensor phases the instants are the agents' own, ``latcoop.data.world.timing``). A
car *moved* on a link when its centre travelled at least ``MIN_MOVE`` metres between the two. Its
footprint at both times (dilated by ``MARGIN``) is where the stale and the true current message
differ because of motion; everything else differs only through the
sender's change of viewpoint and resampling, which no compensator can predict.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from latcoop.data.world.boxes import to_frame
from latcoop.data.world.config import GridConfig

MIN_MOVE = 0.5  # metres between then and now
MARGIN = 0.5  # metres added around each footprint
# metres added around each footprint of forward_motion: a car spans 2-3 feature cells of 2 m whose
# edges mix car and road; labelling the edges with the car's motion keeps an estimate from hedging
# there (without it the estimated motion's median length was a third of the true one on validation)
FORWARD_MARGIN = 1.0


def motion_mask(then: np.ndarray, now: np.ndarray, ego_pose: np.ndarray, grid: GridConfig) -> np.ndarray:
    """Bool [J, H, W] in the ego's grid now: cells covered now or then by a car that moved.

    Args:
        then: [J, N, 5] world boxes (x, y, length, width, yaw) of every car at each link's newest
            capture; now: [N, 5] every car at the ego's present (then == now: an empty mask).
        ego_pose: (x, y, yaw) of the ego now, in the world.
        grid: the BEV grid (cell centres: column = x, row = y, as ``voxels.occupancy``).
    """
    moved = _moved_boxes(then, now, ego_pose, grid)
    mask = np.zeros((len(then), grid.cells, grid.cells), dtype=bool)
    if moved is None:
        return mask
    now, then, link = moved
    for boxes in (now, then):
        box, rows, cols, _, _ = _footprint_cells(boxes, grid, MARGIN)
        mask[link[box], rows, cols] = True
    return mask


def motion_flow(then: np.ndarray, now: np.ndarray, ego_pose: np.ndarray, grid: GridConfig) -> np.ndarray:
    """Float32 [J, 3, H, W]: the backward motion of every cell between t and t - tau_j, and where it is known.

    Channels 0, 1: where the content of the cell at t was at t - tau_j (x, y, metres, the ego's
    frame at t) minus the cell: the point's rigid motion with the car covering it at t, 0 for cells
    no moved car covers. Channel 2: 1 where that is known, 0 on cells that only a moved car's
    footprint *at t - tau* covers (what appears there is whatever the car hid). Same arguments as
    :func:`motion_mask`. A compensator's flow can be trained on it directly.
    """
    flow = np.zeros((len(then), 3, grid.cells, grid.cells), dtype=np.float32)
    flow[:, 2] = 1.0
    moved = _moved_boxes(then, now, ego_pose, grid)
    if moved is None:
        return flow
    now, then, link = moved
    box, rows, cols, _, _ = _footprint_cells(then, grid, 0.0)
    flow[link[box], 2, rows, cols] = 0.0  # vacated (or still covered: set again below)
    _rigid_motion(flow, link, _footprint_cells(now, grid, 0.0), then, grid)
    return flow


def forward_motion(
    then: np.ndarray, now: np.ndarray, ego_pose: np.ndarray, grid: GridConfig, seen: Optional[np.ndarray] = None,
) -> np.ndarray:
    """Float32 [J, 3, H, W]: where the content of each cell at t - tau_j goes by t (the tracks' future).

    The supervision of an estimator that moves the newest received map forward (``bev_flow``): a
    real dataset gives the same from its annotated tracks. In the ego's frame at t (as the received
    maps are warped). Channels 0, 1: the displacement (x, y, metres) between t - tau_j and t of the
    point of the car covering the cell at t - tau_j (its rigid motion: the box's translation and
    turn), 0 elsewhere; channel 2: 1 where a car (moving or parked) covers the cell at t - tau_j, 0
    elsewhere (footprints grown by ``FORWARD_MARGIN``). Same arguments as :func:`motion_mask`, and ``seen`` [J, N] bool: the cars each sender
    saw in its newest received frame (the others are not in its message, so nothing of them can
    move: their cells count as empty); None counts every car. A link whose ``then`` is ``now`` has zero
    displacement.
    """
    links, cars = then.shape[:2]
    out = np.zeros((links, 3, grid.cells, grid.cells), dtype=np.float32)
    if links == 0 or cars == 0:
        return out
    pose = np.asarray(ego_pose, dtype=np.float64)
    link = np.repeat(np.arange(links), cars)
    then = to_frame(np.asarray(then, dtype=np.float64).reshape(-1, 5), pose)  # [J*N, 5]
    now = to_frame(np.broadcast_to(np.asarray(now, dtype=np.float64), (links, cars, 5)).reshape(-1, 5), pose)
    near = _reaches(then, grid)
    if seen is not None:
        near &= np.asarray(seen, dtype=bool).reshape(-1)
    if not near.any():
        return out
    then, now, link = then[near], now[near], link[near]
    _rigid_motion(out, link, _footprint_cells(then, grid, FORWARD_MARGIN), now, grid)
    return out


def _rigid_motion(out: np.ndarray, link: np.ndarray, cells: tuple, other: np.ndarray, grid: GridConfig) -> None:
    """Write into ``out`` [J, 3, H, W], for every footprint cell of ``cells`` (``_footprint_cells``
    of some boxes), where the same point of its car is in the ``other`` boxes (x, y metres minus the
    cell; channel 2 set to 1): the car's rigid motion between the two."""
    which, rows, cols, along, across = cells
    owner = link[which]
    c, s = np.cos(other[which, 4]), np.sin(other[which, 4])
    x = (cols + 0.5) * grid.cell - grid.range
    y = (rows + 0.5) * grid.cell - grid.range
    out[owner, 0, rows, cols] = other[which, 0] + c * along - s * across - x
    out[owner, 1, rows, cols] = other[which, 1] + s * along + c * across - y
    out[owner, 2, rows, cols] = 1.0


def _moved_boxes(then: np.ndarray, now: np.ndarray, ego_pose: np.ndarray, grid: GridConfig):
    """(boxes now, boxes then, link) in the ego's frame, of every (link, car) that moved and can
    reach the grid; None if none did."""
    now = np.asarray(now, dtype=np.float64)  # [N, 5]
    then = np.asarray(then, dtype=np.float64)  # [J, N, 5]
    moved = np.linalg.norm(then[..., :2] - now[None, :, :2], axis=-1) >= MIN_MOVE  # [J, N]
    links, cars = np.nonzero(moved)
    if len(links) == 0:
        return None
    pose = np.asarray(ego_pose, dtype=np.float64)
    boxes_now = to_frame(np.broadcast_to(now, then.shape)[links, cars], pose)
    boxes_then = to_frame(then[links, cars], pose)
    near = _reaches(boxes_now, grid) | _reaches(boxes_then, grid)  # others cannot reach the grid
    if not near.any():
        return None
    return boxes_now[near], boxes_then[near], links[near]


def _reaches(boxes: np.ndarray, grid: GridConfig) -> np.ndarray:
    """Bool [P]: a box [P, 5] (in the ego's frame) can cover a cell of the grid."""
    return (np.abs(boxes[:, :2]) <= grid.range + boxes[:, 2:3]).all(axis=1)


def _footprint_cells(boxes: np.ndarray, grid: GridConfig, margin: float):
    """The grid cells inside each box [P, 5] (dilated by ``margin``): (box index, row, col, along,
    across) per cell, the last two the cell centre's coordinates in its box's frame. Only a square
    window around each box is tested (a car spans a few metres)."""
    n = grid.cells
    half = np.hypot(boxes[:, 2], boxes[:, 3]) / 2 + margin  # [P] circumradius
    size = int(np.ceil(2 * half.max() / grid.cell)) + 2
    first = np.floor((boxes[:, :2] - half[:, None] + grid.range) / grid.cell).astype(np.int64)  # [P, 2] (col, row)
    offsets = np.arange(size)
    cols = first[:, 0, None, None] + offsets[None, None, :]  # [P, 1, S]
    rows = first[:, 1, None, None] + offsets[None, :, None]  # [P, S, 1]
    dx = (cols + 0.5) * grid.cell - grid.range - boxes[:, 0, None, None]
    dy = (rows + 0.5) * grid.cell - grid.range - boxes[:, 1, None, None]
    c, s = np.cos(boxes[:, 4])[:, None, None], np.sin(boxes[:, 4])[:, None, None]
    along, across = c * dx + s * dy, -s * dx + c * dy
    inside = (np.abs(along) <= boxes[:, 2, None, None] / 2 + margin) & (
        np.abs(across) <= boxes[:, 3, None, None] / 2 + margin
    )
    rows, cols = np.broadcast_to(rows, inside.shape), np.broadcast_to(cols, inside.shape)
    inside &= (rows >= 0) & (rows < n) & (cols >= 0) & (cols < n)
    box = np.broadcast_to(np.arange(len(boxes))[:, None, None], inside.shape)[inside]
    return box, rows[inside], cols[inside], along[inside], across[inside]
