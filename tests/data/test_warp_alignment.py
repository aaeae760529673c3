"""A neighbour's grid warped into the ego frame with exact poses puts a static object on the ego's cells.

The grids come from the world's own pipeline (scene.sweep -> voxels), the pose from the dataset's
relative_pose (checked against latcoop.geometry.se2), the warp from latcoop.geometry.warp; the
oracle is scipy's Euclidean distance transform of the ego's own cells.
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.ndimage import distance_transform_edt

from latcoop.data.world.boxes import relative_pose
from latcoop.data.world.config import GridConfig, LidarConfig, WorldConfig
from latcoop.data.world.scene import sweep
from latcoop.data.world.voxels import occupancy, to_agent_frame
from latcoop.geometry import se2
from latcoop.geometry.warp import warp_to_ego

GRID = GridConfig(range=32.0, cell=0.5, z_cells=8, z_min=0.2, z_max=5.0)
WORLD = WorldConfig(grid=GRID, lidar=LidarConfig(channels=32, azimuth_step=0.4, range_noise=0.0))


def scene_with_a_wall(poses: np.ndarray) -> dict:
    """Two agents (no cars) in front of one building whose face x = 18.2 both see."""
    return {
        "seed": np.array(0),
        "car_boxes": np.zeros((1, 0, 5), np.float32),
        "car_height": np.zeros(0, np.float32),
        "buildings": np.array([[20.2, 0.1, 4.0, 30.0, 0.0, 10.0], [-6.0, 20.0, 3.0, 3.0, 0.5, 4.0]], np.float32),
        "agent_pose": poses[:, None].astype(np.float32),
        "agent_height": np.array([2.0, 2.0], np.float32),
        "agent_car": np.array([-1, -1]),
    }


def grid_of(scene: dict, agent: int) -> np.ndarray:
    points = sweep(scene, WORLD, agent, 0, noise=False).points.astype(np.float64)
    return occupancy(to_agent_frame(points, scene["agent_pose"][agent, 0].astype(np.float64)), GRID).max(0)


def test_warped_static_cells_land_on_the_egos():
    poses = np.array([[0.0, 0.0, 0.0], [3.0, -9.0, 0.6]])  # ego, neighbour (world)
    scene = scene_with_a_wall(poses)
    ego, neighbour = grid_of(scene, 0), grid_of(scene, 1)
    pose = relative_pose(poses[1], poses[0])
    assert np.allclose(pose, se2.relative(torch.tensor(poses[1]), torch.tensor(poses[0])).numpy(), atol=1e-9)
    distance = distance_transform_edt(ego == 0)  # cells to the nearest ego-occupied cell

    def warped_distances(error):
        p = se2.compose(torch.tensor(pose), torch.tensor(error)).float()[None]
        warped = warp_to_ego(torch.from_numpy(neighbour).float()[None, None], p, GRID.range, mode="nearest")[0, 0]
        return distance[warped.numpy() > 0]

    exact = warped_distances([0.0, 0.0, 0.0])
    near_wall = exact[exact <= 6]  # the part of the scene both agents see
    assert len(near_wall) > 40
    assert np.median(near_wall) == 0 and (near_wall <= 1.0).mean() > 0.95
    off = warped_distances([1.0, 0.0, 0.0])  # a 1 m (2 cell) pose error is clearly visible
    assert near_wall.mean() < 0.35 and off[off <= 6].mean() > near_wall.mean() + 0.8
