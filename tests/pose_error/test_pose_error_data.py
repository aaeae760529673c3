"""Pose error in the samples (tiny world): only the reported poses move, the same way for every
ego, worker and rebuild; zero std is ``none`` bit for bit; late fusion's Kalman filter receives
the boxes through the same erroneous poses."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from helpers import compose_config
from omegaconf import OmegaConf
from torch.utils.data import DataLoader

from latcoop.core.errors import ConfigError
from latcoop.core.presets import preset as load_preset
from latcoop.data.collate import collate
from latcoop.data.synthetic.datamodule import SyntheticDataModule
from latcoop.geometry import se2
from latcoop.geometry.boxes import transform_boxes
from latcoop.geometry.warp import warp_to_ego
from latcoop.latency.channel import FixedChannel
from latcoop.latency.pose_error import DriftPoseError, GaussianPoseError, NoPoseError
from latcoop.latency.pose_error.base import PoseError
from latcoop.run.build import build_datamodule

CONF = Path(__file__).resolve().parents[2] / "conf"
TAU = 2
LOUD = dict(std_x_m=1.5, std_y_m=0.8, std_yaw_deg=3.0)  # large enough that every pose visibly moves


def _args(**overrides) -> dict:
    args = OmegaConf.to_container(load_preset("data", "tiny"), resolve=True)
    args.pop("name")
    return {**args, **overrides}


def _dataset(pose_error: PoseError | None, split: str = "test", drop: float = 0.3, **overrides):
    """A freshly built split (as a data-loader worker or another DDP rank builds its own)."""
    channel = FixedChannel(tau=TAU, drop=drop, seed=1)
    dm = SyntheticDataModule(channel=channel, pose_error=pose_error, **_args(**overrides))
    dm.prepare_data()
    dm.setup("fit" if split in ("train", "val") else "test")
    return dm.datasets[split]


def _items(data, keys=None) -> list[dict]:
    return [data[k] for k in (keys if keys is not None else range(len(data)))]


def _world(pose: torch.Tensor) -> torch.Tensor:
    return pose.to(torch.float64)


@pytest.fixture(scope="module")
def exact():
    return _items(_dataset(NoPoseError()))


def test_only_the_reported_pose_moves(exact):
    """Ground truth, supervision, grids and latencies are those of ``none``; history_pose is not."""
    noisy = _items(_dataset(GaussianPoseError(**LOUD, ego=True, seed=2)))
    moved = 0
    for a, b in zip(exact, noisy, strict=True):
        for key in a:
            if key == "history_pose":
                continue
            if key == "meta":
                assert {k: v for k, v in a[key].items() if k != "neighbours"} == {k: v for k, v in b[key].items() if k != "neighbours"}
            elif a[key] is None:
                assert b[key] is None
            else:
                assert torch.equal(a[key], b[key]), key
        delivered = a["neighbour_mask"]
        assert torch.equal(b["history_pose"][~delivered], torch.zeros_like(b["history_pose"][~delivered]))
        moved += int((b["history_pose"][delivered] != a["history_pose"][delivered]).all(-1).sum())
    k = exact[0]["history_pose"].shape[1]
    assert moved == sum(int(a["neighbour_mask"].sum()) for a in exact) * k  # every received frame, on every axis


def test_motion_supervision_keeps_the_true_pose():
    exact = _items(_dataset(NoPoseError(), supervision="motion"))
    noisy = _items(_dataset(GaussianPoseError(**LOUD), supervision="motion"))
    for a, b in zip(exact, noisy, strict=True):
        assert torch.equal(a["current_pose"], b["current_pose"]) and torch.equal(a["current_bev"], b["current_bev"])
        assert torch.equal(a["motion_mask"], b["motion_mask"])


@pytest.mark.parametrize("ego", [False, True])
def test_history_pose_is_the_reported_pose_in_the_believed_ego_frame(ego):
    """Against an independent composition with latcoop.geometry.se2 from the scene's true poses."""
    model = DriftPoseError(time_constant_s=1.0, **LOUD, ego=ego, seed=7)
    data = _dataset(model)
    scene_poses = {s: torch.from_numpy(scene["agent_pose"].astype(np.float64)) for s, scene in enumerate(data.scenes)}
    for i in range(0, len(data), 3):
        item = data[i]
        meta = item["meta"]
        s, t, ego_index, neighbours = meta["scene"], meta["t"], meta["ego"], torch.as_tensor(meta["neighbours"])
        true = scene_poses[s]
        errors = torch.from_numpy(model.errors("test", s, true.shape[0], true.shape[1]))
        reported = se2.compose(true, errors)  # each agent's pose o its error, in its own frame
        believed = reported[ego_index, t] if ego else true[ego_index, t]
        frames = t - item["tau"][:, None] - torch.arange(data.history - 1, -1, -1)[None, :]
        expected = se2.relative(reported[neighbours[:, None], frames], believed)
        delivered = item["neighbour_mask"]
        got = item["history_pose"].to(torch.float64)
        torch.testing.assert_close(got[delivered][..., :2], expected[delivered][..., :2], atol=2e-5, rtol=0)
        yaw_gap = se2.wrap_angle(got[delivered][..., 2] - expected[delivered][..., 2])
        torch.testing.assert_close(yaw_gap, torch.zeros_like(yaw_gap), atol=1e-6, rtol=0)


def test_every_ego_receives_the_same_broadcast_pose():
    """Two egos at one time step hear the same neighbour frame: its reported world pose is one."""
    data = _dataset(GaussianPoseError(**LOUD, seed=3), drop=0.0)  # ego exact: its true pose maps back to the world
    by_time: dict[tuple[int, int], list[dict]] = {}
    for item in _items(data):
        by_time.setdefault((item["meta"]["scene"], item["meta"]["t"]), []).append(item)
    compared = 0
    for (s, t), items in by_time.items():
        world = torch.from_numpy(data.scenes[s]["agent_pose"].astype(np.float64))
        heard: dict[int, torch.Tensor] = {}
        for item in items:
            in_world = se2.compose(world[item["meta"]["ego"], t], _world(item["history_pose"]))
            for slot, agent in enumerate(item["meta"]["neighbours"].tolist()):
                if not item["neighbour_mask"][slot]:
                    continue
                if agent in heard:
                    torch.testing.assert_close(in_world[slot], heard[agent], atol=5e-5, rtol=0)
                    compared += 1
                heard[agent] = in_world[slot]
    assert compared == len(by_time)  # the RSU, heard by both vehicles at every time step


def test_rebuilt_datasets_and_worker_processes_agree():
    """The same seed gives the same errors in a rebuilt dataset and in a data-loader worker."""
    model = DriftPoseError(time_constant_s=2.0, **LOUD, ego=True, seed=11)
    one, two = _dataset(model), _dataset(DriftPoseError(time_constant_s=2.0, **LOUD, ego=True, seed=11))
    first, second = _items(one), _items(two)
    for a, b in zip(first, second, strict=True):
        assert torch.equal(a["history_pose"], b["history_pose"])
    loader = DataLoader(two, batch_size=len(two), num_workers=1, collate_fn=collate)
    batch = next(iter(loader))  # built in a worker process
    assert torch.equal(batch.history_pose, torch.stack([a["history_pose"] for a in first]))
    other = _items(_dataset(DriftPoseError(time_constant_s=2.0, **LOUD, ego=True, seed=12)))
    assert not all(torch.equal(a["history_pose"], b["history_pose"]) for a, b in zip(first, other, strict=True))


def test_training_epochs_draw_anew_and_evaluation_repeats():
    data = _dataset(GaussianPoseError(**LOUD, seed=4), split="train")
    i = 5
    assert torch.equal(data[i]["history_pose"], data[(0, i)]["history_pose"])  # plain keys are epoch 0
    assert torch.equal(data[(1, i)]["history_pose"], data[(1, i)]["history_pose"])  # two reads, one draw
    assert not torch.equal(data[(0, i)]["history_pose"], data[(1, i)]["history_pose"])
    assert torch.equal(data[(0, i)]["gt_boxes"], data[(1, i)]["gt_boxes"])


@pytest.mark.parametrize(
    "model",
    [
        GaussianPoseError(std_x_m=0.0, std_y_m=0.0, std_yaw_deg=0.0, ego=True, seed=3),
        DriftPoseError(time_constant_s=0.7, std_x_m=0.0, std_y_m=0.0, std_yaw_deg=0.0, ego=True, seed=3),
    ],
    ids=["gaussian", "drift"],
)
def test_zero_std_is_none_bit_for_bit(model, exact):
    zero = _items(_dataset(model))
    gen = torch.Generator().manual_seed(0)
    for a, b in zip(exact, zero, strict=True):
        assert torch.equal(a["history_pose"], b["history_pose"])
        mask = a["neighbour_mask"]
        if not mask.any():
            continue
        poses_a, poses_b = a["history_pose"][mask].flatten(0, 1), b["history_pose"][mask].flatten(0, 1)
        grids = a["history_bev"][mask].flatten(0, 1)
        features = torch.randn(poses_a.shape[0], 6, 16, 16, generator=gen)
        assert torch.equal(warp_to_ego(grids, poses_a, 32.0), warp_to_ego(grids, poses_b, 32.0))
        assert torch.equal(warp_to_ego(features, poses_a, 32.0), warp_to_ego(features, poses_b, 32.0))


def _late_kalman_detector():
    from latcoop.core import registry
    from latcoop.model.detector import CollaborativeDetector

    cfg = OmegaConf.create({
        "data": {"grid": _args()["grid"], "history": 3},
        "encoder": OmegaConf.load(CONF / "encoder" / "bev_unet.yaml"),
        "compensator": OmegaConf.load(CONF / "compensator" / "kalman.yaml"),
        "fuser": OmegaConf.load(CONF / "fuser" / "late.yaml"),
        "head": OmegaConf.load(CONF / "head" / "anchor.yaml"),
    })
    parts = {g: registry.build(g, OmegaConf.to_container(cfg[g], resolve=True)) for g in ("encoder", "compensator", "fuser", "head")}
    torch.manual_seed(0)
    model = CollaborativeDetector(**parts, range_m=32.0).eval()
    with torch.no_grad():  # an untrained head that still detects plenty (spread scores, no background prior)
        model.head.cls.bias.zero_()
        model.head.cls.weight.normal_(0.0, 50.0)
    return model


def test_kalman_late_fusion_receives_boxes_through_the_reported_pose(exact):
    """The Kalman filter's input boxes are the neighbours' own detections moved by the reported
    pose: with pose error they differ from the exact ones by exactly (reported o true^-1)."""
    model = _late_kalman_detector()
    seen: list[tuple[torch.Tensor, torch.Tensor]] = []
    model.compensator.register_forward_pre_hook(lambda module, args: seen.append((args[0].clone(), args[2].clone())))
    noisy = _items(_dataset(GaussianPoseError(**LOUD, seed=8)))
    keys = [i for i, a in enumerate(exact) if a["neighbour_mask"].any()][:4]
    batch_exact, batch_noisy = collate([exact[i] for i in keys]), collate([noisy[i] for i in keys])
    with torch.no_grad():
        model.detect(batch_exact)
        model.detect(batch_noisy)
    (boxes_exact, mask_exact), (boxes_noisy, mask_noisy) = seen
    assert torch.equal(mask_exact, mask_noisy) and int(mask_exact.sum()) > 20
    present = batch_exact.neighbour_mask
    true, reported = batch_exact.history_pose[present], batch_noisy.history_pose[present]  # [E, k, 3]
    delta = se2.compose(reported.double(), se2.inverse(true.double())).float()  # exact ego frame -> noisy one
    expected = transform_boxes(boxes_exact, delta[:, :, None, :].expand(-1, -1, boxes_exact.shape[2], -1))
    m = mask_exact
    torch.testing.assert_close(boxes_noisy[m][:, :4], expected[m][:, :4], atol=2e-3, rtol=0)
    yaw_gap = se2.wrap_angle(boxes_noisy[m][:, 4] - expected[m][:, 4])
    assert yaw_gap.abs().max() < 1e-4
    assert (boxes_noisy[m][:, :2] - boxes_exact[m][:, :2]).norm(dim=-1).min() > 0  # and they did move


def test_data_without_reported_poses_refuses_a_pose_error(tmp_path):
    random_cfg = compose_config(["data=random", "pose_error=gaussian"], tmp_path)
    with pytest.raises(ConfigError, match=r"data=random does not model pose error.*pose_error=none"):
        build_datamodule(random_cfg)
    batch = next(iter(build_datamodule(compose_config(["data=random"], tmp_path)).train_dataloader()))  # none is fine
    assert torch.isfinite(batch.history_pose).all()
    dm = build_datamodule(compose_config(["data=tiny", "pose_error=drift", "pose_error.std_x_m=0.5"], tmp_path))
    assert isinstance(dm.pose_error, DriftPoseError) and dm.pose_error.std_x_m == 0.5
