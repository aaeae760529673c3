"""Pose error through the V2X-Sim adapter: the shared sample builder perturbs only the reported poses."""

from __future__ import annotations

import numpy as np
import torch
from v2xsim_fixture import GRID, SCENES

from latcoop.data.v2xsim import V2XSimDataModule
from latcoop.geometry import se2
from latcoop.latency.channel.fixed import FixedChannel
from latcoop.latency.pose_error import DriftPoseError, NoPoseError


def _items(fixture, tmp_path, pose_error) -> tuple[list[dict], list[dict]]:
    dm = V2XSimDataModule(
        FixedChannel(tau=1), str(fixture.root), GRID, history=2, max_tau=2, cache_dir=str(tmp_path / "cache"),
        scenes=SCENES, agents=fixture.agents, pose_error=pose_error,
    )
    dm.setup("fit")
    data = dm.datasets["train"]
    return [data[i] for i in range(len(data))], data.scenes


def test_only_the_reported_pose_moves(v2xsim, tmp_path):
    exact, _ = _items(v2xsim, tmp_path, NoPoseError())
    model = DriftPoseError(time_constant_s=1.0, std_x_m=1.0, std_y_m=0.5, std_yaw_deg=2.0, seed=1)
    noisy, scenes = _items(v2xsim, tmp_path, model)
    usable_links = 0
    for a, b in zip(exact, noisy, strict=True):
        for key in a:
            if key not in ("history_pose", "meta") and a[key] is not None:
                assert torch.equal(a[key], b[key]), key  # ground truth, grids, masks, supervision poses
        usable = b["neighbour_mask"]
        assert not b["history_pose"][~usable].any()  # masked slots stay zero
        meta = b["meta"]
        true = torch.from_numpy(scenes[meta["scene"]]["agent_pose"].astype(np.float64))
        errors = torch.from_numpy(model.errors("train", meta["scene"], true.shape[0], true.shape[1]))
        frames = meta["t"] - b["tau"][:, None] - torch.arange(1, -1, -1)[None, :]
        expected = se2.relative(se2.compose(true, errors)[torch.as_tensor(meta["neighbours"])[:, None], frames], true[meta["ego"], meta["t"]])
        got = b["history_pose"].double()
        if not usable.any():
            continue
        torch.testing.assert_close(got[usable][..., :2], expected[usable][..., :2], atol=2e-5, rtol=0)
        assert se2.wrap_angle(got[usable][..., 2] - expected[usable][..., 2]).abs().max() < 1e-6
        assert (got[usable] != a["history_pose"][usable].double()).all()
        usable_links += int(usable.sum())
    assert usable_links > 0
