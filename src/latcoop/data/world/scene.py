"""One scene: town, traffic, agents, and every agent's LiDAR sweep and BEV grid per frame.

A scene is a dict of numpy arrays (what the cache stores):

- ``seed`` int64 scalar; ``buildings`` [NB, 6] (x, y, length, width, yaw, height)
- ``car_boxes`` [T, N, 5] world (x, y, length, width, yaw); ``car_height`` [N]; ``car_parked`` [N]
  bool; ``car_speed`` [T, N] m/s (moving cars first, then parked)
- ``agent_pose`` [A, T, 3] world sensor pose; ``agent_height`` [A]; ``agent_car`` [A] own car index
  (-1 for the RSU); agents are the connected vehicles first, then the RSU
- ``counts`` [A, T, N] uint16 LiDAR points of each agent on each car (whole sensor range)
- ``bev`` [A, T, Z*H*W/8] bit-packed occupancy in each agent's own frame (voxels.unpack)
- only with sensor phases (``data.timing``, ``latcoop.data.world.timing``): ``capture_us`` [A, T]
  int64 each capture's instant and ``agent_cars`` [A, T, N, 5] the traffic then; ``agent_pose``
  and every sweep are then taken at those instants, ``car_boxes`` stays at the frame ticks

Everything is a deterministic function of (world config, seed): each stage draws from its own
numpy Generator seeded from the scene seed, never from global state.
"""

from __future__ import annotations

import numpy as np

from latcoop.data.world.agents import choose_agents
from latcoop.data.world.config import WorldConfig
from latcoop.data.world.lidar import Sweep, cast, point_counts
from latcoop.data.world.timing import cars_at_capture, draw_capture_us, traffic_at
from latcoop.data.world.town import Town
from latcoop.data.world.traffic import simulate
from latcoop.data.world.voxels import occupancy, pack, to_agent_frame


def scene_seed(split_seed: int, index: int) -> int:
    """The seed of scene ``index`` of a split (independent streams per split and index)."""
    return int(np.random.SeedSequence([int(split_seed), int(index)]).generate_state(1, dtype=np.uint64)[0] >> 1)


def _stage_rng(seed: int, stage: int, *extra: int) -> np.random.Generator:
    return np.random.default_rng([int(seed), stage, *[int(e) for e in extra]])


def sweep(
    scene: dict[str, np.ndarray], cfg: WorldConfig, agent: int, t: int, noise: bool = True,
    cars_at: int | np.ndarray | None = None,
) -> Sweep:
    """Agent ``agent``'s sweep at frame ``t`` in world coordinates (hit ids index cars, then buildings).

    The agent's own car is not cast against (the sensor sits on its roof); the cars are where they
    were at the agent's capture instant of frame ``t``. ``cars_at``: cast from
    the pose (and with the range noise) of frame ``t`` against the cars of frame ``cars_at``: what
    the agent would have seen had the traffic already moved on; or boxes [N, 5] of every car to cast
    against instead (e.g. extrapolated ones).
    """
    if cars_at is None:
        boxes_now = cars_at_capture(scene, agent, t)
    else:
        boxes_now = scene["car_boxes"][cars_at] if np.ndim(cars_at) == 0 else cars_at
    cars = np.column_stack([boxes_now, scene["car_height"]]).astype(np.float64)
    n_cars = len(cars)
    keep = np.flatnonzero(np.arange(n_cars) != scene["agent_car"][agent])
    boxes = np.concatenate([cars[keep], scene["buildings"].astype(np.float64)])
    ids = np.concatenate([keep, n_cars + np.arange(len(scene["buildings"]))])
    pose = scene["agent_pose"][agent, t].astype(np.float64)
    origin = np.array([pose[0], pose[1], float(scene["agent_height"][agent])])
    rng = _stage_rng(int(scene["seed"]), 3, agent, t) if noise else None
    result = cast(origin, float(pose[2]), boxes, cfg.lidar, rng)
    hit = np.where(result.hit >= 0, ids[np.maximum(result.hit, 0)], result.hit)
    return Sweep(points=result.points, hit=hit.astype(np.int32))


def generate_scene(cfg: WorldConfig, seed: int) -> dict[str, np.ndarray]:
    """Simulate one scene and render every agent's BEV per frame."""
    town = Town(cfg.town, _stage_rng(seed, 0))
    traffic = simulate(town, cfg.traffic, cfg.frames, _stage_rng(seed, 1))
    agents = choose_agents(town, traffic, cfg.agents, _stage_rng(seed, 2))
    n_agents, n_cars = len(agents.car), traffic.boxes.shape[1]
    scene: dict[str, np.ndarray] = {
        "seed": np.array(seed, dtype=np.int64),
        "buildings": town.buildings.astype(np.float32),
        "car_boxes": traffic.boxes.astype(np.float32),
        "car_height": traffic.heights.astype(np.float32),
        "car_parked": traffic.parked,
        "car_speed": traffic.speed.astype(np.float32),
        "agent_pose": agents.pose.astype(np.float32),
        "agent_height": agents.height.astype(np.float32),
        "agent_car": agents.car.astype(np.int64),
    }
    if not cfg.timing.synchronised:
        _capture_at_phases(scene, cfg, traffic.boxes, agents.car, _stage_rng(seed, 4))
    counts = np.zeros((n_agents, cfg.frames, n_cars), dtype=np.uint16)
    bev = []
    for a in range(n_agents):  # a handful of agents x frames; each sweep is vectorised
        for t in range(cfg.frames):
            result = sweep(scene, cfg, a, t)
            counts[a, t] = np.minimum(point_counts(result, n_cars), np.iinfo(np.uint16).max)
            bev.append(pack(_grid(scene, cfg, a, t, result)))
    scene["counts"] = counts
    scene["bev"] = np.stack(bev).reshape(n_agents, cfg.frames, -1)
    return scene


def _capture_at_phases(scene: dict[str, np.ndarray], cfg: WorldConfig, car_boxes: np.ndarray, own_car: np.ndarray, rng) -> None:
    """Each agent's capture instants, the traffic at them, and the vehicles' poses then (the RSU stands still)."""
    capture = draw_capture_us(cfg.timing, len(own_car), cfg.frames, rng)
    cars = traffic_at(car_boxes, capture)  # [A, T, N, 5]
    pose = scene["agent_pose"].copy()
    vehicles = np.flatnonzero(own_car >= 0)
    pose[vehicles] = cars[vehicles, :, own_car[vehicles]][..., [0, 1, 4]]
    scene.update(capture_us=capture, agent_cars=cars.astype(np.float32), agent_pose=pose.astype(np.float32))


def _grid(scene: dict[str, np.ndarray], cfg: WorldConfig, agent: int, t: int, result: Sweep) -> np.ndarray:
    local = to_agent_frame(result.points.astype(np.float64), scene["agent_pose"][agent, t].astype(np.float64))
    return occupancy(local, cfg.grid)


def moved_grid(
    scene: dict[str, np.ndarray], cfg: WorldConfig, agent: int, t: int, cars_at: int | np.ndarray
) -> np.ndarray:
    """Occupancy [Z, H, W] in the agent's frame at ``t`` of its sweep from ``t`` against the cars of
    frame ``cars_at`` (or boxes [N, 5]): the agent's grid of frame t, changed only where the traffic moved."""
    return _grid(scene, cfg, agent, t, sweep(scene, cfg, agent, t, cars_at=cars_at))
