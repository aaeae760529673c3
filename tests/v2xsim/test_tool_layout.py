"""Data laid out exactly as today's create_data_det.py lays it: the split lists, the RSU's cars,
the ground-truth radius and a vehicle whose every keyframe was skipped."""

from __future__ import annotations

import shutil

import numpy as np
from v2xsim_fixture import GRID, SCENES, FixtureGrid, box_targets, box_to_local, write_v2xsim

from latcoop.core.presets import preset as load_preset
from latcoop.data.v2xsim import V2XSimDataModule
from latcoop.latency.channel.ideal import IdealChannel

# coperception/utils/v2x_sim_scene_split/{val,test}_scenes.txt, typed here from the tool's files
TOOL_VAL = [1, 3, 4, 63, 65, 68, 76, 78, 79, 84]
TOOL_TEST = [5, 8, 19, 27, 28, 29, 91, 92, 96, 97]
TOOL_TRAIN = sorted(set(range(100)) - set(TOOL_VAL) - set(TOOL_TEST))


def test_the_tool_layout_loads_with_the_default_split(tmp_path):
    written = {"train": [0], "val": [1], "test": [5]}
    copies = {split: [s for s in ids if s not in written[split]] for split, ids in (("train", TOOL_TRAIN), ("val", TOOL_VAL), ("test", TOOL_TEST))}
    fixture = write_v2xsim(tmp_path / "V2X-Sim-det", scenes=written, frames=6, skip=(), copies=copies)
    dm = V2XSimDataModule(IdealChannel(), str(fixture.root), GRID, history=2, max_tau=1, cache_dir=str(tmp_path / "cache"), agents=4)
    assert dm.scenes == {"train": TOOL_TRAIN, "val": TOOL_VAL, "test": TOOL_TEST}
    dm.setup("test")
    assert sorted(int(s["scene_id"]) for s in dm.datasets["test"].scenes) == TOOL_TEST
    assert len(dm.datasets["test"]) > 0


def test_the_rsu_keeps_a_car_over_its_origin_and_vehicles_drop_their_own(v2xsim, tmp_path):
    dm = V2XSimDataModule(IdealChannel(), str(v2xsim.root), GRID, history=3, max_tau=2, cache_dir=str(tmp_path / "cache"), scenes=SCENES, agents=4)
    scene = dm.load_split("train")[0]
    rsu_boxes = scene["agent_boxes"][0, 0][scene["agent_box_mask"][0, 0]]
    assert len(rsu_boxes) == v2xsim.boxes[0].shape[1]  # every car, the one under the RSU included
    assert np.abs(rsu_boxes[:, :2]).max(axis=1).min() < 1e-3  # that car's centre is the RSU's origin
    for agent in v2xsim.own_car:
        boxes = scene["agent_boxes"][agent, 0][scene["agent_box_mask"][agent, 0]]
        assert len(boxes) == v2xsim.boxes[0].shape[1] - 1
        assert np.linalg.norm(boxes[:, :2], axis=1).min() > 1.0  # no box at its own origin


def _copy(v2xsim, tmp_path):
    root = tmp_path / "data"
    for split in ("train", "val", "test"):
        shutil.copytree(v2xsim.root / split, root / split)
    return root


def test_ground_truth_reaches_half_a_metre_outside_the_grid(v2xsim, tmp_path):
    """A box at 32.3 m (kept by the tool, |x| <= 32.5) is ground truth; the 32 m square was wrong."""
    root = _copy(v2xsim, tmp_path)
    path = root / "train" / "agent1" / "0_4" / "0.npy"
    record = np.load(path, allow_pickle=True).item()
    pose = v2xsim.poses[0][1, 4]
    local = np.array([box_to_local(pose, b) for c, b in enumerate(v2xsim.boxes[0][4]) if c != v2xsim.own_car[1]])
    edge = np.array([[32.3, -20.0, 4.5, 2.0, 0.0]])
    record.update(box_targets(np.concatenate([local, edge]), FixtureGrid()))
    np.save(path, record, allow_pickle=True)
    dm = V2XSimDataModule(IdealChannel(), str(root), GRID, history=3, max_tau=2, cache_dir=str(tmp_path / "cache"), scenes=SCENES, agents=4)
    dm.setup("fit")
    data = dm.datasets["train"]
    (row,) = [i for i, (_, t, e) in enumerate(data.index) if (t, e) == (4, 1)]
    item = data[row]
    gt = item["gt_boxes"][item["gt_mask"]].numpy()
    assert len(gt) == len(local) + 1
    assert np.abs(gt[:, 0] - 32.3).min() < 1e-3


def test_a_vehicle_whose_every_keyframe_was_skipped_is_absent(v2xsim, tmp_path):
    """The tool writes no folder for a keyframe without a car in range; all of them skipped = absent."""
    root = _copy(v2xsim, tmp_path)
    for folder in (root / "train" / "agent2").glob("0_*"):
        shutil.rmtree(folder)
    dm = V2XSimDataModule(IdealChannel(), str(root), GRID, history=3, max_tau=2, cache_dir=str(tmp_path / "cache"), scenes=SCENES, agents=4)
    dm.setup("fit")
    data = dm.datasets["train"]
    scene = data.scenes[0]
    assert scene["agent_car"].tolist() == [-1, 1, -1, -1] and not scene["present"][2].any()
    item = data[0]
    assert not item["neighbour_mask"][list(item["meta"]["neighbours"]).index(2)]


def test_data_check_finds_the_mirror_and_the_matrix_direction(v2xsim, tmp_path, capsys):
    from latcoop.cli.main import main
    from latcoop.data.v2xsim.check import check

    out = tmp_path / "check.png"
    args = ["data", "check", "data=v2xsim", f"data.root={v2xsim.root}", "data.grid.cell=1.0", "data.grid.z_cells=5", "data.agents=4"]
    assert main([*args, f"out={out}"]) == 0
    text = capsys.readouterr().out
    assert "data.boxes_mirrored=true fits" in text and "the matrices fit latcoop's reading" in text
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    cfg = load_preset("data", "v2xsim")
    cfg.merge_with({"root": str(v2xsim.root), "grid": GRID, "agents": 4})
    result = check(cfg, tmp_path / "direct.png")
    assert result.box_fit[True] > 0.8 > 0.5 > result.box_fit[False]
    assert result.overlay["as documented"] > 0.6 > 0.3 > result.overlay["inverted"]
    assert main([*args, "scene=99"]) == 2  # not on disk: one clear line
    assert "Scene 99" in capsys.readouterr().err


def test_the_overlay_tolerance_does_not_wrap_around_the_grid():
    from latcoop.data.v2xsim.check import overlay_score
    from latcoop.data.world.config import GridConfig

    grid = GridConfig(range=4.0, cell=1.0, z_cells=1)
    ego = np.zeros((8, 8), dtype=bool)
    ego[3, 0] = True  # the ego's grid: one occupied cell at the left edge
    neighbour = np.zeros((8, 8), dtype=bool)
    neighbour[3, 7] = True  # the neighbour's at the right edge, moved by the identity
    assert overlay_score(ego, neighbour, np.eye(4), grid) == 0.0
    neighbour[3, 7], neighbour[3, 1] = False, True  # one cell beside the ego's: within tolerance
    assert overlay_score(ego, neighbour, np.eye(4), grid) == 1.0
