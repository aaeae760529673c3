"""Samples, collation and the data module on the tiny world, against naive reference computations."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from latcoop.core.errors import ConfigError, DataError
from latcoop.core.presets import preset as load_preset
from latcoop.core.records import CollabBatch
from latcoop.data.collate import collate
from latcoop.data.synthetic.datamodule import SyntheticDataModule
from latcoop.data.world.voxels import unpack
from latcoop.geometry import se2
from latcoop.latency.channel import ExponentialChannel, FixedChannel, IdealChannel


@pytest.fixture(scope="module")
def tiny_module():
    from omegaconf import OmegaConf

    args = OmegaConf.to_container(load_preset("data", "tiny"), resolve=True)
    args.pop("name")
    dm = SyntheticDataModule(channel=FixedChannel(tau=2, drop=0.3, seed=1), **args)
    dm.prepare_data()
    dm.setup("fit")
    dm.setup("test")
    return dm, args


def test_samples_near_the_scene_start_are_excluded(tiny_module):
    dm, args = tiny_module
    data = dm.datasets["train"]
    k, reach = args["history"], dm.reach
    assert reach == max(args["max_tau"], 2)
    assert data.index[:, 1].min() == reach + k - 1
    vehicles = args["agents"]["vehicles"]
    assert len(data) == args["scenes"]["train"] * (args["frames"] - (reach + k - 1)) * vehicles
    # a channel reaching further excludes more
    long = SyntheticDataModule(channel=FixedChannel(tau=8), **{**args, "max_tau": 0})
    long.setup("test")
    assert long.reach == 8 and long.datasets["test"].index[:, 1].min() == 8 + k - 1


def test_collated_batch_follows_the_contract(tiny_module):
    dm, args = tiny_module
    batch = next(iter(dm.train_dataloader()))
    assert isinstance(batch, CollabBatch)
    B, J, k = args["batch_size"], dm.neighbours, args["history"]
    Z, n = args["grid"]["z_cells"], int(2 * args["grid"]["range"] / args["grid"]["cell"])
    assert batch.ego_bev.shape == (B, Z, n, n) and batch.ego_bev.dtype == torch.float32
    assert batch.history_bev.shape == (B, J, k, Z, n, n)
    assert batch.history_pose.shape == (B, J, k, 3) and batch.history_pose.dtype == torch.float32
    assert batch.tau.shape == (B, J) and batch.tau.dtype == torch.int64
    assert batch.neighbour_mask.shape == (B, J) and batch.neighbour_mask.dtype == torch.bool
    assert batch.current_bev.shape == (B, J, Z, n, n) and batch.current_pose.shape == (B, J, 3)
    M = batch.gt_boxes.shape[1]
    assert batch.gt_boxes.shape == (B, M, 5) and batch.gt_mask.shape == (B, M) and batch.gt_mask.dtype == torch.bool
    assert batch.history_gt_boxes.shape[:3] == (B, J, k) and batch.history_gt_boxes.shape[-1] == 5
    assert batch.history_gt_mask.shape == batch.history_gt_boxes.shape[:-1]
    assert (batch.gt_boxes[~batch.gt_mask] == 0).all()
    assert set(torch.unique(batch.ego_bev).tolist()) <= {0.0, 1.0}
    assert batch.meta["t"].shape == (B,) and batch.meta["neighbours"].shape == (B, J)
    assert batch.to("cpu").batch_size == B and batch.history == k


def test_history_frames_poses_and_drops_match_a_naive_reference(tiny_module):
    dm, args = tiny_module
    data = dm.datasets["train"]
    grid, k = dm.world.grid, args["history"]
    seen_drop = seen_link = False
    for i in range(0, len(data), 7):
        sample = data[i]
        s, t, ego = (int(v) for v in data.index[i])
        scene = data.scenes[s]
        neighbours = [a for a in range(scene["bev"].shape[0]) if a != ego]
        ego_pose = torch.as_tensor(scene["agent_pose"][ego, t], dtype=torch.float64)
        for j, agent in enumerate(neighbours):
            if not sample["neighbour_mask"][j]:
                seen_drop = True
                assert sample["tau"][j] == 0 and (sample["history_bev"][j] == 0).all()
                continue
            seen_link = True
            assert sample["tau"][j] == 2
            for q in range(k):  # oldest first: frame t - tau - (k - 1 - q)
                frame = t - 2 - (k - 1 - q)
                expected = unpack(scene["bev"][agent, frame], grid)
                assert np.array_equal(sample["history_bev"][j, q].numpy(), expected)
                pose = torch.as_tensor(scene["agent_pose"][agent, frame], dtype=torch.float64)
                oracle = se2.relative(pose, ego_pose)
                assert torch.allclose(sample["history_pose"][j, q].double(), oracle, atol=1e-4)
            current = se2.relative(torch.as_tensor(scene["agent_pose"][agent, t], dtype=torch.float64), ego_pose)
            assert torch.allclose(sample["current_pose"][j].double(), current, atol=1e-4)
            assert np.array_equal(sample["current_bev"][j].numpy(), unpack(scene["bev"][agent, t], grid))
    assert seen_drop and seen_link


def test_ground_truth_matches_a_naive_loop(tiny_module):
    dm, _ = tiny_module
    data = dm.datasets["train"]
    for i in range(0, len(data), 11):
        sample = data[i]
        s, t, ego = (int(v) for v in data.index[i])
        scene = data.scenes[s]
        ego_pose = torch.as_tensor(scene["agent_pose"][ego, t], dtype=torch.float64)
        expected = []
        for car, box in enumerate(scene["car_boxes"][t]):  # naive reference: one car at a time
            if car == scene["agent_car"][ego] or scene["counts"][:, t, car].sum() == 0:
                continue
            xy = se2.apply(se2.inverse(ego_pose), torch.as_tensor(box[:2], dtype=torch.float64))
            if abs(xy[0]) <= 32 and abs(xy[1]) <= 32:
                yaw = math.remainder(float(box[4]) - float(ego_pose[2]), 2 * math.pi)
                expected.append([float(xy[0]), float(xy[1]), float(box[2]), float(box[3]), yaw])
        got = sample["gt_boxes"][sample["gt_mask"]].double().numpy()
        assert len(got) == len(expected)
        if expected:
            expected = np.array(sorted(expected))
            got = np.array(sorted(got.tolist()))
            assert np.allclose(got[:, :4], expected[:, :4], atol=1e-3)
            assert np.allclose(np.cos(got[:, 4] - expected[:, 4]), 1.0, atol=1e-5)


def test_visible_rule_is_a_subset_of_all(tiny_module):
    dm, args = tiny_module
    every = SyntheticDataModule(channel=IdealChannel(), **{**args, "gt_rule": "all"})
    every.setup("test")
    vis, alll = dm.datasets["test"], every.datasets["test"]
    more = 0
    for i in range(0, len(vis), 5):
        a, b = vis[i]["gt_mask"].sum().item(), alll[i]["gt_mask"].sum().item()
        assert a <= b
        more += b - a
    assert more > 0  # some cars in range are seen by nobody
    with pytest.raises(ConfigError, match="gt_rule"):
        SyntheticDataModule(channel=IdealChannel(), **{**args, "gt_rule": "seen"})


def test_val_and_test_draws_are_reproducible_and_train_changes_with_epoch(tiny_module):
    dm, args = tiny_module
    one = SyntheticDataModule(channel=ExponentialChannel(mean=2, max_tau=5, seed=4), **args)
    two = SyntheticDataModule(channel=ExponentialChannel(mean=2, max_tau=5, seed=4), **args)
    one.setup("test"), two.setup("test")
    taus1 = [one.datasets["test"][i]["tau"] for i in range(len(one.datasets["test"]))]
    taus2 = [two.datasets["test"][i]["tau"] for i in range(len(two.datasets["test"]))]
    assert all(torch.equal(a, b) for a, b in zip(taus1, taus2, strict=True))
    one.setup("fit")
    train = one.datasets["train"]
    epoch0 = torch.stack([train[(0, i)]["tau"] for i in range(len(train))])
    epoch1 = torch.stack([train[(1, i)]["tau"] for i in range(len(train))])
    assert not torch.equal(epoch0, epoch1)
    assert torch.equal(epoch0, torch.stack([train[i]["tau"] for i in range(len(train))]))


def test_datamodule_errors_are_clear(tiny_module, tmp_path):
    _, args = tiny_module
    blocker = tmp_path / "file"
    blocker.write_text("x")
    bad = SyntheticDataModule(channel=IdealChannel(), **{**args, "cache_dir": str(blocker / "cache")})
    with pytest.raises(DataError, match="cannot be created"):
        bad.prepare_data()
    with pytest.raises(ConfigError, match="no samples"):
        short = SyntheticDataModule(channel=IdealChannel(), **{**args, "frames": 8, "max_tau": 8})
        short.setup("test")
    with pytest.raises(ConfigError, match="different scenes"):
        SyntheticDataModule(channel=IdealChannel(), **{**args, "seeds": {"train": 1, "val": 1, "test": 2}})
    dm = SyntheticDataModule(channel=IdealChannel(), **args)
    with pytest.raises(ConfigError, match="max_tau"):
        dm.train_channel = FixedChannel(tau=9)


def test_collate_rejects_mixed_shapes(tiny_module):
    dm, _ = tiny_module
    a = dm.datasets["train"][0]
    b = dict(a, history_bev=a["history_bev"][:, :2])
    with pytest.raises(DataError, match="share history shapes"):
        collate([a, b])
    assert collate([a]).gt_boxes.shape[0] == 1


def test_prepare_data_returns_every_scene_file_and_registry_builds_it(tiny_module):
    from latcoop.core import registry
    dm, args = tiny_module
    paths = dm.prepare_data()
    assert len(paths) == sum(args["scenes"].values()) and all(p.exists() for p in paths)
    built = registry.build("data", {"name": "synthetic", **args}, channel=IdealChannel())
    assert isinstance(built, SyntheticDataModule) and built.neighbours == args["agents"]["vehicles"]
