"""Points -> binary BEV occupancy [Z, H, W] in an agent's own frame (docs/conventions.md).

Cell (z, row, col) covers x in [-range + col*cell, ...), y in [-range + row*cell, ...) and
z in [z_min + z*z_cell, ...): W is x, H is y. Points below ``z_min`` (ground returns) or above
``z_max`` are dropped, as V2X-Sim's preprocessing effectively does with its height band.
"""

from __future__ import annotations

import numpy as np

from latcoop.data.world.config import GridConfig


def to_agent_frame(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """World points [P, 3] -> the frame of an agent at world pose (x, y, yaw); z is kept (height above ground)."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    dx, dy = points[:, 0] - pose[0], points[:, 1] - pose[1]
    return np.column_stack([c * dx + s * dy, -s * dx + c * dy, points[:, 2]])


def occupancy(points: np.ndarray, grid: GridConfig) -> np.ndarray:
    """Binary occupancy uint8 [Z, H, W] of agent-frame points [P, 3]."""
    n = grid.cells
    col = np.floor((points[:, 0] + grid.range) / grid.cell).astype(np.int64)
    row = np.floor((points[:, 1] + grid.range) / grid.cell).astype(np.int64)
    lev = np.floor((points[:, 2] - grid.z_min) / grid.z_cell).astype(np.int64)
    keep = (col >= 0) & (col < n) & (row >= 0) & (row < n) & (lev >= 0) & (lev < grid.z_cells)
    occ = np.zeros((grid.z_cells, n, n), dtype=np.uint8)
    occ[lev[keep], row[keep], col[keep]] = 1
    return occ


def pack(occ: np.ndarray) -> np.ndarray:
    """Binary grids [..., Z, H, W] -> bit-packed uint8 [..., Z*H*W/8] (8x smaller on disk and in memory)."""
    return np.packbits(occ.reshape(*occ.shape[:-3], -1), axis=-1)


def unpack(packed: np.ndarray, grid: GridConfig) -> np.ndarray:
    """Inverse of ``pack``: uint8 [..., Z, H, W]."""
    n = grid.cells
    size = grid.z_cells * n * n
    return np.unpackbits(packed, axis=-1, count=size).reshape(*packed.shape[:-1], grid.z_cells, n, n)
