"""The world: determinism, traffic sanity (shapely overlap oracle), grid convention, bad configs."""

from __future__ import annotations

import numpy as np
import pytest
from omegaconf import OmegaConf
from shapely.geometry import Polygon

from latcoop.core.errors import ConfigError
from latcoop.core.presets import preset as load_preset
from latcoop.data.world.boxes import corners, overlap_matrix
from latcoop.data.world.config import GridConfig, world_config
from latcoop.data.world.scene import generate_scene, scene_seed
from latcoop.data.world.town import Town
from latcoop.data.world.traffic import simulate
from latcoop.data.world.voxels import occupancy, unpack

WORLD_KEYS = ("frames", "town", "traffic", "agents", "lidar", "grid")


def tiny_world(preset):
    args = preset()
    return world_config(**{k: args[k] for k in WORLD_KEYS})


@pytest.fixture(scope="module")
def tiny_scenes():
    args = OmegaConf.to_container(load_preset("data", "tiny"), resolve=True)
    cfg = world_config(**{k: args[k] for k in WORLD_KEYS})
    a = generate_scene(cfg, scene_seed(5, 0))
    return cfg, a, generate_scene(cfg, scene_seed(5, 0)), generate_scene(cfg, scene_seed(5, 1))


def test_same_seed_is_byte_identical_and_other_seeds_differ(tiny_scenes):
    _, a, b, c = tiny_scenes
    assert a.keys() == b.keys()
    for key in a:
        assert a[key].dtype == b[key].dtype and a[key].tobytes() == b[key].tobytes(), key
    assert a["bev"].tobytes() != c["bev"].tobytes()
    assert not np.allclose(a["car_boxes"], c["car_boxes"])


def test_tiny_world_has_a_grid_per_agent_and_frame(tiny_scenes):
    # (how fast scenes generate is measured by `make world-stats` / docs/world.md, not asserted here:
    # a wall-clock bound fails on a busy machine and says nothing about correctness)
    cfg, a, _, _ = tiny_scenes
    assert a["bev"].shape[:2] == (cfg.agents.count, cfg.frames)


def test_moving_cars_never_overlap_and_keep_sizes(preset):
    cfg = tiny_world(preset)
    from latcoop.data.world.config import TrafficConfig

    traffic_cfg = TrafficConfig(moving=14, parked=10)
    rng = np.random.default_rng(3)
    town = Town(cfg.town, rng)
    traffic = simulate(town, traffic_cfg, 30, rng)
    for t in range(traffic.boxes.shape[0]):
        polys = [Polygon(c) for c in corners(traffic.boxes[t])]
        for i in range(len(polys)):
            for j in range(i + 1, len(polys)):
                assert polys[i].intersection(polys[j]).area < 1e-6, (t, i, j)
    lengths, widths = traffic.boxes[0, :, 2], traffic.boxes[0, :, 3]
    assert lengths.min() >= 3.8 and lengths.max() <= 5.2 and widths.min() >= 1.7 and widths.max() <= 2.1
    moving = ~traffic.parked
    assert traffic.speed[:, moving].max() <= traffic_cfg.speed[1] + 1e-6
    assert traffic.speed[:, moving].mean() > 3.0  # they do drive
    turned = np.abs(np.angle(np.exp(1j * (traffic.boxes[-1, moving, 4] - traffic.boxes[0, moving, 4]))))
    assert (np.abs(turned - np.pi / 2) < 0.2).any()  # some cars turned at an intersection
    assert np.array_equal(traffic.boxes[0, traffic.parked], traffic.boxes[-1, traffic.parked])
    # buildings never overlap cars
    build = town.buildings[:, :5]
    assert not overlap_matrix(traffic.boxes[:, :].reshape(-1, 5), build).any()


def test_overlap_matrix_matches_shapely():
    rng = np.random.default_rng(0)
    boxes = np.column_stack([rng.uniform(-5, 5, (40, 2)), rng.uniform(1, 5, 40), rng.uniform(1, 3, 40), rng.uniform(-3, 3, 40)])
    ours = overlap_matrix(boxes, boxes)
    polys = [Polygon(c) for c in corners(boxes)]
    oracle = np.array([[p.intersection(q).area > 1e-9 for q in polys] for p in polys])
    assert np.array_equal(ours, oracle)


def test_grid_convention_w_is_x_h_is_y():
    grid = GridConfig(range=32.0, cell=0.5, z_cells=8, z_min=0.2, z_max=5.0)
    pts = np.array([[10.1, -3.2, 1.0], [-31.9, 31.9, 4.9], [5.0, 5.0, 0.05], [40.0, 0.0, 1.0]])
    occ = occupancy(pts, grid)
    # cell centre x = -range + (c + 0.5) * cell -> c = floor((x + range) / cell)
    assert occ[1, 57, 84] == 1 and occ[7, 127, 0] == 1
    assert occ.sum() == 2  # a ground return (z < z_min) and an out-of-range point are dropped
    from latcoop.data.world.voxels import pack

    assert np.array_equal(unpack(pack(occ), grid), occ)


def test_agents_are_near_each_other_and_rsu_is_raised(tiny_scenes):
    cfg, a, _, _ = tiny_scenes
    assert (a["agent_car"][:-1] >= 0).all() and a["agent_car"][-1] == -1
    assert a["agent_height"][-1] == cfg.agents.rsu_height
    # a connected vehicle's pose is its car's pose
    car = a["agent_car"][0]
    assert np.allclose(a["agent_pose"][0, :, :2], a["car_boxes"][:, car, :2])
    # every ego sees something of its neighbours' surroundings: mean distance below the LiDAR range
    d = np.linalg.norm(a["agent_pose"][:, None, :, :2] - a["agent_pose"][None, :, :, :2], axis=-1).mean()
    assert d < cfg.lidar.max_range


@pytest.mark.parametrize(
    "changes, words",
    [
        ({"traffic": {"moving": 400}}, "cannot flow: the town's lanes hold"),
        ({"traffic": {"moving": 60}, "town": {"blocks": 2, "block_size": 18.0}}, r"flows up to half of that \(24\)"),
        ({"traffic": {"speed": [10.0, 40.0]}}, "simulated up to 25"),
        ({"traffic": {"turn_speed": 0.0}}, "turn_speed=0.0"),
        ({"traffic": {"parked": 900}}, "Cannot fit"),
        ({"agents": {"vehicles": 20}, "traffic": {"moving": 10}}, "moving cars"),
        ({"grid": {"range": 32.0, "cell": 0.7}}, "whole cells"),
        ({"town": {"bloks": 3}}, "unknown key"),
        ({"traffic": {"speed": [15, 5]}}, "low <= high"),
    ],
)
def test_impossible_worlds_are_config_errors(preset, changes, words):
    args = preset()
    merged = {k: args[k] for k in WORLD_KEYS}
    for key, value in changes.items():
        merged[key] = value
    with pytest.raises(ConfigError, match=words):
        cfg = world_config(**merged)
        generate_scene(cfg, 1)


def test_paper_grid_preset_works(preset):
    args = preset("paper_grid")
    cfg = world_config(
        frames=3, town=args["town"], traffic=args["traffic"], agents={**args["agents"], "vehicles": 1}, lidar=args["lidar"], grid=args["grid"]
    )
    assert (cfg.grid.cells, cfg.grid.z_cells, cfg.grid.cell) == (256, 13, 0.25)
    assert abs(cfg.grid.z_cell - 0.4) < 1e-9
    scene = generate_scene(cfg, 3)
    occ = unpack(scene["bev"], cfg.grid)
    assert occ.shape == (2, 3, 13, 256, 256) and occ.sum() > 100


def test_points_in_boxes_agrees_with_shapely():
    from shapely.geometry import Point

    from latcoop.data.world.boxes import points_in_boxes

    rng = np.random.default_rng(5)
    boxes = np.column_stack([rng.uniform(-5, 5, (6, 2)), rng.uniform(2, 6, 6), rng.uniform(1, 3, 6), rng.uniform(-3, 3, 6)])
    points = rng.uniform(-8, 8, (300, 2))
    got = points_in_boxes(points, boxes)
    for n, box in enumerate(boxes):
        polygon = Polygon(corners(box))
        expected = np.array([polygon.contains(Point(p)) for p in points])
        assert (got[n] == expected).all()
    assert got.any() and not got.all()
