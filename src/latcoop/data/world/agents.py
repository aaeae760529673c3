"""Agents: connected vehicles chosen among the moving cars, and one road-side unit (RSU).

The RSU stands on a sidewalk corner of an interior intersection with a raised sensor. The
connected vehicles are drawn at random among the moving cars whose mean distance (over the
scene) to the RSU (or, without an RSU, to a random moving car) is at most ``radius``; if fewer
cars qualify, the nearest ones are taken. So their views overlap without all sitting at the
same intersection. Agent order: vehicles
first, the RSU last.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from latcoop.data.world.config import AgentsConfig
from latcoop.data.world.town import Town
from latcoop.data.world.traffic import Traffic


@dataclass
class Agents:
    pose: np.ndarray  # [A, T, 3] world (x, y, yaw) of each sensor's ground point
    height: np.ndarray  # [A] sensor height above ground
    car: np.ndarray  # [A] index of the agent's own car in the traffic, -1 for the RSU
    is_rsu: np.ndarray  # [A] bool


def choose_agents(town: Town, traffic: Traffic, cfg: AgentsConfig, rng: np.random.Generator) -> Agents:
    frames = traffic.boxes.shape[0]
    moving = np.flatnonzero(~traffic.parked)
    track = traffic.boxes[:, moving, :2]  # [T, M, 2]
    if cfg.rsu:
        rsu = town.rsu_pose(rng)
        anchor = np.broadcast_to(rsu[:2], (frames, 2))
    else:
        anchor = track[:, int(rng.integers(len(moving)))]
    mean_distance = np.linalg.norm(track - anchor[:, None], axis=-1).mean(axis=0)
    near = np.flatnonzero(mean_distance <= cfg.radius)
    if len(near) >= cfg.vehicles:  # a random pick among the cars that stay near the anchor
        chosen = moving[np.sort(rng.choice(near, cfg.vehicles, replace=False))]
    else:  # too few: the nearest ones
        chosen = moving[np.sort(np.argsort(mean_distance, kind="stable")[: cfg.vehicles])]
    pose = traffic.boxes[:, chosen][..., [0, 1, 4]].transpose(1, 0, 2)
    height = np.full(cfg.vehicles, cfg.vehicle_sensor_height)
    car = chosen.astype(np.int64)
    if cfg.rsu:
        pose = np.concatenate([pose, np.broadcast_to(rsu, (1, frames, 3))], axis=0)
        height = np.append(height, cfg.rsu_height)
        car = np.append(car, -1)
    return Agents(pose=pose.copy(), height=height, car=car, is_rsu=car < 0)
