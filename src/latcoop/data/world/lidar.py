"""Vectorised LiDAR ray casting against boxes (cars, buildings) and the ground plane.

A spinning sensor fires ``channels`` elevations at every azimuth step. Each ray is written as
``p(r) = o + r (cos phi, sin phi, tan eps)`` with r the horizontal distance, which splits the
box test in two: a 2-D slab test per (azimuth, box) gives the r-interval over the footprint, a
1-D test per (channel, box) gives the r-interval inside the box's height band [0, h]; their
intersection is the hit. Only (azimuth, box) pairs that hit in 2-D are expanded over channels, so
the cost is ~ (azimuths x boxes) + (hits x channels). No Python loop over rays or boxes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from latcoop.data.world.config import LidarConfig

GROUND = -1  # hit id of ground returns


@dataclass
class Sweep:
    """One LiDAR sweep in world coordinates."""

    points: np.ndarray  # [P, 3] float32 world x, y, z
    hit: np.ndarray  # [P] int: index of the box hit, or GROUND


def ray_angles(cfg: LidarConfig) -> tuple[np.ndarray, np.ndarray]:
    """Azimuths (relative to the sensor heading) and elevations, in radians."""
    azimuth = np.deg2rad(np.arange(0.0, 360.0, cfg.azimuth_step))
    elevation = np.deg2rad(np.linspace(cfg.fov_down, cfg.fov_up, cfg.channels)) if cfg.channels > 1 else np.deg2rad(
        np.array([(cfg.fov_down + cfg.fov_up) / 2])
    )
    return azimuth, elevation


def cast(origin: np.ndarray, heading: float, boxes: np.ndarray, cfg: LidarConfig, rng: np.random.Generator | None) -> Sweep:
    """Cast one sweep from ``origin`` (x, y, z) against ``boxes`` [B, 6] (x, y, length, width, yaw, height).

    Boxes stand on the ground (z from 0 to height). ``rng`` adds Gaussian range noise
    (``cfg.range_noise``); None gives exact hits. Rays that hit nothing within ``max_range`` give no point.
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 6)
    azimuth, elevation = ray_angles(cfg)
    phi = azimuth + heading
    tan_e, cos_e = np.tan(elevation), np.cos(elevation)
    ox, oy, oz = (float(v) for v in origin)
    n_az, n_ch = len(phi), len(elevation)

    # ground: z(r) = oz + r tan(eps) = 0
    with np.errstate(divide="ignore"):
        r_ground = np.where(tan_e < 0, -oz / np.where(tan_e < 0, tan_e, -1.0), np.inf)
    best = np.broadcast_to(r_ground, (n_az, n_ch)).copy()
    hit = np.where(np.isfinite(best), GROUND, -2)

    if len(boxes):
        # 2-D slab test in each box's frame: [n_az, B]
        cx, cy, hl, hw, yaw = boxes[:, 0], boxes[:, 1], boxes[:, 2] / 2, boxes[:, 3] / 2, boxes[:, 4]
        cb, sb = np.cos(yaw), np.sin(yaw)
        lx = cb * (ox - cx) + sb * (oy - cy)
        ly = -sb * (ox - cx) + cb * (oy - cy)
        rel = phi[:, None] - yaw[None, :]
        dx, dy = np.cos(rel), np.sin(rel)
        dx = np.where(np.abs(dx) < 1e-12, 1e-12, dx)
        dy = np.where(np.abs(dy) < 1e-12, 1e-12, dy)
        tx1, tx2 = (-hl - lx) / dx, (hl - lx) / dx
        ty1, ty2 = (-hw - ly) / dy, (hw - ly) / dy
        r_in = np.maximum(np.minimum(tx1, tx2), np.minimum(ty1, ty2))
        r_out = np.minimum(np.maximum(tx1, tx2), np.maximum(ty1, ty2))
        a_idx, b_idx = np.nonzero((r_out >= np.maximum(r_in, 0.0)) & (r_in > 0))  # sorted by azimuth
        if len(a_idx):
            # vertical band per (channel, box): oz + r tan(eps) in [0, h]
            h = boxes[:, 5]
            with np.errstate(divide="ignore", invalid="ignore"):
                z0 = (0.0 - oz) / tan_e[:, None]
                z1 = (h[None, :] - oz) / tan_e[:, None]
            flat = tan_e[:, None] == 0
            inside_band = (oz >= 0) & (oz <= h)[None, :]
            lo = np.where(flat, np.where(inside_band, -np.inf, np.inf), np.minimum(z0, z1))
            hi = np.where(flat, np.where(inside_band, np.inf, -np.inf), np.maximum(z0, z1))
            enter = np.maximum(np.maximum(r_in[a_idx, b_idx][:, None], lo[:, b_idx].T), 0.0)  # [P, C]
            leave = np.minimum(r_out[a_idx, b_idx][:, None], hi[:, b_idx].T)
            r_pair = np.where(enter <= leave, enter, np.inf)
            starts = np.flatnonzero(np.concatenate([[True], a_idx[1:] != a_idx[:-1]]))
            rows = a_idx[starts]
            nearest = np.minimum.reduceat(r_pair, starts, axis=0)
            best[rows] = np.minimum(best[rows], nearest)
            won = np.isfinite(r_pair) & (r_pair == best[a_idx])
            p, c = np.nonzero(won)
            hit[a_idx[p], c] = b_idx[p]

    distance = best / cos_e[None, :]  # 3-D range
    valid = np.isfinite(best) & (distance <= cfg.max_range)
    if rng is not None and cfg.range_noise > 0:
        distance = distance + rng.normal(0.0, cfg.range_noise, distance.shape)
    r = distance * cos_e[None, :]
    ai, ci = np.nonzero(valid)
    rr = r[ai, ci]
    points = np.column_stack([ox + rr * np.cos(phi[ai]), oy + rr * np.sin(phi[ai]), oz + rr * tan_e[ci]])
    return Sweep(points=points.astype(np.float32), hit=hit[ai, ci].astype(np.int32))


def point_counts(sweep: Sweep, num_boxes: int) -> np.ndarray:
    """Points per box [num_boxes] (ground returns are not counted)."""
    ids = sweep.hit[sweep.hit >= 0]
    return np.bincount(ids, minlength=num_boxes)[:num_boxes]
