"""The V2X-Sim adapter against a fixture written in the release's on-disk format from known boxes and points."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import box_polygon
from shapely.geometry import Point
from v2xsim_fixture import GRID, POINTLESS_CAR, SCENES, box_to_local, to_local

from latcoop.data.v2xsim import V2XSimDataModule
from latcoop.data.world.config import GridConfig
from latcoop.data.world.voxels import unpack
from latcoop.latency.channel.fixed import FixedChannel
from latcoop.latency.channel.ideal import IdealChannel


def module(fixture, tmp_path, tau: int = 0, **kwargs) -> V2XSimDataModule:
    channel = IdealChannel() if tau == 0 else FixedChannel(tau=tau)
    args = dict(history=3, max_tau=2, cache_dir=str(tmp_path / "cache"), scenes=SCENES, agents=fixture.agents)
    args.update(kwargs)
    dm = V2XSimDataModule(channel, str(fixture.root), GRID, **args)
    dm.setup("fit")
    return dm


def relative(a, b) -> np.ndarray:
    """Pose a in the frame of pose b (independent of latcoop's SE(2) helpers)."""
    local = to_local(b, np.asarray(a[None, :2]))[0]
    return np.array([local[0], local[1], (a[2] - b[2] + math.pi) % (2 * math.pi) - math.pi])


def test_occupancy_is_the_written_voxels_and_absent_agents_are_empty(v2xsim, tmp_path):
    scene = module(v2xsim, tmp_path).datasets["train"].scenes[0]
    grid = GridConfig(**GRID)
    for (s, agent, t), occ in v2xsim.occupancy.items():
        if s == 0:
            np.testing.assert_array_equal(unpack(scene["bev"][agent, t], grid), occ)
    assert not scene["present"][3].any() and not unpack(scene["bev"][3], grid).any()  # placeholders
    assert not scene["present"][2, 6] and scene["present"][2, 5]  # the skipped keyframe
    assert scene["agent_car"].tolist() == [-1, 1, 2, -1]  # egos: the present vehicles


def test_ground_truth_is_the_known_boxes_without_the_own_car(v2xsim, tmp_path):
    data = module(v2xsim, tmp_path).datasets["train"]
    for i in range(len(data)):
        item = data[i]
        t, ego = item["meta"]["t"], item["meta"]["ego"]
        pose = v2xsim.poses[0][ego, t]
        cars = [c for c in range(v2xsim.boxes[0].shape[1]) if c != v2xsim.own_car[ego]]
        expected = np.array([box_to_local(pose, v2xsim.boxes[0][t, c]) for c in cars])
        got = item["gt_boxes"][item["gt_mask"]].numpy()
        assert len(got) == len(expected)
        order = [int(np.argmin(np.linalg.norm(got[:, :2] - e[:2], axis=1))) for e in expected]
        np.testing.assert_allclose(got[order, :4], expected[:, :4], atol=1e-4)
        dyaw = (got[order, 4] - expected[:, 4] + math.pi) % (2 * math.pi) - math.pi
        np.testing.assert_allclose(dyaw, 0.0, atol=1e-4)  # heading, not only the footprint


def overlay_fraction(item, cell: float, half: float, fixture) -> tuple[float, float]:
    """(box cells that are occupied, occupied cells inside a box), by shapely point-in-polygon;
    the fixture's car without points is left out (nothing can be occupied under it)."""
    occupied = item["ego_bev"].numpy().max(axis=0) > 0
    t, ego = item["meta"]["t"], item["meta"]["ego"]
    hidden = box_to_local(fixture.poses[0][ego, t], fixture.boxes[0][t, POINTLESS_CAR])
    gt = item["gt_boxes"][item["gt_mask"]].numpy()
    boxes = [box_polygon(b) for b in gt if np.linalg.norm(b[:2] - hidden[:2]) > 0.5]
    rows, cols = np.nonzero(occupied)
    centres = [Point(-half + (c + 0.5) * cell, -half + (r + 0.5) * cell) for r, c in zip(rows, cols, strict=True)]
    in_box = np.mean([any(b.buffer(cell).contains(p) for b in boxes) for p in centres])
    hits = []
    for b in boxes:
        x0, y0, x1, y1 = b.bounds
        cells = [(r, c) for r in range(occupied.shape[0]) for c in range(occupied.shape[1])
                 if x0 <= -half + (c + 0.5) * cell <= x1 and y0 <= -half + (r + 0.5) * cell <= y1
                 and b.buffer(-0.6 * cell).contains(Point(-half + (c + 0.5) * cell, -half + (r + 0.5) * cell))]
        hits += [occupied[r, c] for r, c in cells]
    return float(np.mean(hits)), float(in_box)


def test_box_cells_coincide_with_occupied_cells(v2xsim, tmp_path):
    item = module(v2xsim, tmp_path).datasets["train"][0]
    box_cells_occupied, occupied_in_boxes = overlay_fraction(item, GRID["cell"], GRID["range"], v2xsim)
    assert box_cells_occupied > 0.9 and occupied_in_boxes > 0.95


def test_without_undoing_the_release_mirror_the_overlay_fails(v2xsim, tmp_path):
    item = module(v2xsim, tmp_path, boxes_mirrored=False).datasets["train"][0]
    box_cells_occupied, _ = overlay_fraction(item, GRID["cell"], GRID["range"], v2xsim)
    assert box_cells_occupied < 0.5


def test_neighbour_transforms_match_the_files_and_the_known_poses(v2xsim, tmp_path):
    data = module(v2xsim, tmp_path).datasets["train"]
    item = data[0]
    t, ego, neighbours = item["meta"]["t"], item["meta"]["ego"], item["meta"]["neighbours"]
    record = np.load(v2xsim.root / "train" / f"agent{ego}" / f"0_{t}" / "0.npy", allow_pickle=True).item()
    for slot, j in enumerate(neighbours):
        if not item["neighbour_mask"][slot]:
            continue
        m = record["trans_matrices"][j]  # agent j's LiDAR -> the ego's LiDAR, the same keyframe
        from_file = np.array([m[0, 3], m[1, 3], math.atan2(m[1, 0], m[0, 0])])
        np.testing.assert_allclose(item["history_pose"][slot, -1].numpy(), from_file, atol=1e-4)
        np.testing.assert_allclose(item["current_pose"][slot].numpy(), from_file, atol=1e-4)


def test_late_messages_carry_the_sender_pose_at_capture_in_the_ego_frame_now(v2xsim, tmp_path):
    data = module(v2xsim, tmp_path, tau=1).datasets["train"]
    checked = 0
    for i in range(len(data)):
        item = data[i]
        t, ego, neighbours = item["meta"]["t"], item["meta"]["ego"], item["meta"]["neighbours"]
        for slot, j in enumerate(neighbours):
            if item["neighbour_mask"][slot]:
                for q, frame in enumerate(range(t - 1 - 2, t)):  # t - tau - (k-1) .. t - tau
                    expected = relative(v2xsim.poses[0][j, frame], v2xsim.poses[0][ego, t])
                    np.testing.assert_allclose(item["history_pose"][slot, q].numpy(), expected, atol=1e-4)
                checked += 1
    assert checked > 0


def test_absent_agents_and_skipped_keyframes_are_masked(v2xsim, tmp_path):
    data = module(v2xsim, tmp_path, tau=1).datasets["train"]
    rows = {(int(t), int(e)) for _, t, e in data.index}
    assert (6, 2) not in rows and (5, 2) in rows  # no sample for an ego without its keyframe
    for i in range(len(data)):
        item = data[i]
        t, neighbours = item["meta"]["t"], list(item["meta"]["neighbours"])
        mask = item["neighbour_mask"].numpy()
        assert not mask[neighbours.index(3)]  # placeholder agent
        assert not item["history_bev"][neighbours.index(3)].any()
        if 2 in neighbours:
            needs_skipped = 6 in range(t - 3, t) or t == 6
            assert mask[neighbours.index(2)] == (not needs_skipped)
            if needs_skipped:
                assert item["tau"][neighbours.index(2)] == 0 and not item["history_gt_mask"][neighbours.index(2)].any()


def test_the_cache_is_reused_and_memory_mapped(v2xsim, tmp_path):
    first = module(v2xsim, tmp_path).datasets["train"].scenes[0]
    second = module(v2xsim, tmp_path).datasets["train"].scenes[0]
    assert isinstance(second["bev"], np.memmap)
    np.testing.assert_array_equal(np.asarray(first["bev"]), np.asarray(second["bev"]))


@pytest.mark.parametrize("bad", [{"train": [0], "val": [0], "test": [2]}, {"train": [], "val": [1], "test": [2]}])
def test_bad_scene_lists_are_config_errors(v2xsim, tmp_path, bad):
    from latcoop.core.errors import ConfigError

    with pytest.raises(ConfigError, match="data.scenes"):
        V2XSimDataModule(IdealChannel(), str(v2xsim.root), GRID, scenes=bad, agents=4)
