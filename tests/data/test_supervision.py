"""data.supervision=motion: the newest received grid re-rendered with the traffic of t."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from latcoop.core.errors import ConfigError
from latcoop.core.presets import preset as load_preset
from latcoop.data.synthetic.datamodule import SyntheticDataModule
from latcoop.data.world.scene import moved_grid
from latcoop.data.world.voxels import unpack
from latcoop.latency.channel import FixedChannel


def _module(supervision: str, tau: int = 3, **overrides) -> SyntheticDataModule:
    args = OmegaConf.to_container(load_preset("data", "tiny"), resolve=True)
    args.pop("name")
    args.update(overrides, supervision=supervision)
    dm = SyntheticDataModule(channel=FixedChannel(tau=tau, drop=0.25, seed=3), **args)
    dm.prepare_data()
    dm.setup("fit")
    return dm


@pytest.fixture(scope="module")
def pair():
    return _module("current"), _module("motion")


def test_moved_grid_with_the_same_traffic_is_the_stored_grid(pair):
    dm = pair[0]
    scene = dm.datasets["train"].scenes[0]
    for agent, t in ((0, 5), (2, 11)):
        stored = unpack(scene["bev"][agent, t], dm.world.grid)
        assert np.array_equal(moved_grid(scene, dm.world, agent, t, cars_at=t), stored)


def test_motion_target_keeps_the_stale_pose_and_differs_only_by_traffic(pair):
    current, motion = (dm.datasets["train"] for dm in pair)
    changed, motion_diff, current_diff = 0, 0, 0
    for i in range(0, len(current), 7):
        a, b = current[i], motion[i]
        late = b["neighbour_mask"] & (b["tau"] > 0)
        assert torch.equal(a["history_bev"], b["history_bev"])  # the inputs are the same
        # late links: the target is seen from the stale pose, never cached by key
        assert torch.equal(b["current_pose"][late], b["history_pose"][late, -1])
        assert (b["current_key"][late] == -1).all() and torch.equal(b["current_key"][~late], a["current_key"][~late])
        # links without latency, and absent ones, keep today's target
        assert torch.equal(b["current_bev"][~late], a["current_bev"][~late])
        # a re-rendered target is the stale grid plus what the traffic changed: only where cars
        # were or are (and the free space they open or close) -- never a shifted viewpoint
        stale = b["history_bev"][late, -1]
        changed += int((b["current_bev"][late] != stale).any(dim=(1, 2, 3)).sum())
        motion_diff += int((b["current_bev"][late] != stale).sum())
        current_diff += int((a["current_bev"][late] != stale).sum())
    assert changed > 0  # the tiny world's cars move
    assert motion_diff < current_diff / 2  # most of today's stale-vs-target difference is the viewpoint


def test_unknown_supervision_is_a_clear_error():
    with pytest.raises(ConfigError, match="data.supervision='future'.*current, motion"):
        _module("future")


def test_the_extrapolated_target_is_nearer_the_true_traffic_than_the_stale_grid(pair):
    """data.supervision=extrapolated: the stale pose and inputs as motion's, and a grid that, where
    cars kept their motion for tau = 3 frames, mostly shows them where they are (the motion target)."""
    motion, extrapolated = pair[1].datasets["train"], _module("extrapolated").datasets["train"]
    stale_off, extrapolated_off = 0, 0
    for i in range(0, len(motion), 7):
        a, b = motion[i], extrapolated[i]
        late = b["neighbour_mask"] & (b["tau"] > 0)
        assert torch.equal(a["history_bev"], b["history_bev"]) and torch.equal(a["current_pose"], b["current_pose"])
        assert torch.equal(a["current_bev"][~late], b["current_bev"][~late])
        stale_off += int((b["history_bev"][late, -1] != a["current_bev"][late]).sum())
        extrapolated_off += int((b["current_bev"][late] != a["current_bev"][late]).sum())
    assert 0 < extrapolated_off < stale_off / 2
