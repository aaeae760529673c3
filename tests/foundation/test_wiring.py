"""The detector wires every fuser (and every compensator with DiscoNet) on random batches."""

from __future__ import annotations

import pytest
import torch
from helpers import compose_config

from latcoop.cli.main import config_groups
from latcoop.core.errors import ConfigError
from latcoop.run.build import build_datamodule, build_model

BASE = ["data=random", "data.grid.cell=2.0", "data.batch_size=3"]


def first_batch(cfg):
    datamodule = build_datamodule(cfg)
    return next(iter(datamodule.train_dataloader()))


def train_step(model, batch) -> dict:
    out = model(batch)
    losses = model._losses(batch, out)
    losses["loss"].backward()
    return losses


@pytest.mark.parametrize("fuser", config_groups()["fuser"])
def test_every_fuser_trains_and_detects(fuser, tmp_path):
    cfg = compose_config([*BASE, f"fuser={fuser}"], tmp_path)
    model = build_model(cfg)
    batch = first_batch(cfg)
    losses = train_step(model, batch)
    assert torch.isfinite(losses["loss"])
    model.eval()
    with torch.no_grad():
        detections = model.detect(batch)
    assert detections.boxes.shape[0] == batch.batch_size and detections.boxes.shape[-1] == 5


@pytest.mark.parametrize("compensator", [c for c in config_groups()["compensator"] if c != "kalman"])
def test_every_feature_compensator_trains_with_disconet(compensator, tmp_path):
    cfg = compose_config([*BASE, "fuser=disconet", f"compensator={compensator}", "channel=fixed", "channel.tau=2"], tmp_path)
    model = build_model(cfg)
    losses = train_step(model, first_batch(cfg))
    assert torch.isfinite(losses["loss"])
    trainable = [p for p in model.compensator.parameters() if p.requires_grad]
    if trainable:
        assert "feature" in losses  # supervision from the neighbours' true current frames
        assert all(p.grad is not None for p in trainable), "a compensator parameter got no gradient"


def test_kalman_needs_late_fusion(tmp_path):
    with pytest.raises(ConfigError, match="fuser=late"):
        build_model(compose_config([*BASE, "fuser=disconet", "compensator=kalman"], tmp_path))
    model = build_model(compose_config([*BASE, "fuser=late", "compensator=kalman"], tmp_path))
    model.eval()
    cfg = compose_config([*BASE, "fuser=late", "compensator=kalman"], tmp_path)
    with torch.no_grad():
        assert model.detect(first_batch(cfg)).boxes.shape[-1] == 5


@pytest.mark.parametrize(("compensator", "frames"), [("none", 1), ("ve", 3)])
def test_batch_is_processed_in_one_encoder_call(compensator, frames, tmp_path):
    """No Python loop over samples or agents: the encoder runs once per forward pass, on the ego
    frames plus the received frames the compensator reads (only the newest for `none`)."""
    cfg = compose_config([*BASE, "fuser=disconet", f"compensator={compensator}", "channel=fixed", "channel.tau=2"], tmp_path)
    model = build_model(cfg)
    batch = first_batch(cfg)
    calls = []
    model.encoder.register_forward_hook(lambda module, args, out: calls.append(args[0].shape[0]))
    model(batch)
    present = int(batch.neighbour_mask.sum())
    assert present > 0
    assert calls == [batch.batch_size + present * frames]


def test_absent_neighbours_do_not_change_the_output(tmp_path):
    cfg = compose_config([*BASE, "fuser=mean"], tmp_path)
    model = build_model(cfg).eval()
    batch = first_batch(cfg)
    batch.neighbour_mask[:, -1] = False
    with torch.no_grad():
        before = model(batch)["fused"]
        batch.history_bev[:, -1] = torch.rand_like(batch.history_bev[:, -1])
        after = model(batch)["fused"]
    torch.testing.assert_close(before, after)


def test_late_fusion_drops_boxes_outside_the_ego_view():
    """Neighbour boxes beyond the ego's grid square or on the ego car are not kept."""
    from latcoop.model.pipelines.late import in_ego_view

    boxes = torch.tensor([[[[10.0, 5.0, 4.5, 2.0, 0.0], [40.0, 0.0, 4.5, 2.0, 0.0], [0.3, -0.2, 4.5, 2.0, 0.1],
                            [-31.0, 31.5, 4.5, 2.0, 0.0], [0.0, -33.0, 4.5, 2.0, 0.0]]]])
    mask = torch.ones(boxes.shape[:-1], dtype=torch.bool)
    kept = in_ego_view(boxes, mask, range_m=32.0)
    assert kept.tolist() == [[[True, False, False, True, False]]]
    assert not in_ego_view(boxes, torch.zeros_like(mask), 32.0).any()


@pytest.mark.parametrize(("overrides", "wanted"), [([], False), (["model.flow_weight=1.0"], True), (["+data.motion_flow=true"], True)])
def test_batches_carry_the_world_motion_only_when_something_reads_it(overrides, wanted, tmp_path):
    """motion_flow costs ~5 ms a sample: built only for flow supervision, or when asked for."""
    datamodule = build_datamodule(compose_config(["data=tiny", *overrides], tmp_path))
    assert datamodule.motion_flow is wanted


def test_fase_without_fuse_attention_supervises_its_attention_but_lets_the_fuser_compute_its_own(tmp_path):
    """compensator.fuse_attention=false: the fuser gets no attention (so it computes that of the
    estimated feature, and the detection loss reaches the feature through it), while the estimated
    attention is still trained by the attention loss; true (the paper's form) hands it over."""
    overrides = [*BASE, "fuser=disconet", "compensator=fase", "channel=fixed", "channel.tau=2"]
    for fuse in (True, False):
        torch.manual_seed(0)
        model = build_model(compose_config([*overrides, f"compensator.fuse_attention={str(fuse).lower()}"], tmp_path))
        with torch.no_grad():  # away from the identity start, where W~ equals the attention of F~
            for parameter in model.compensator.parameters():
                parameter.add_(0.1 * torch.randn_like(parameter))
        batch = first_batch(compose_config(overrides, tmp_path))
        handed = []
        handle = model.fuser.register_forward_hook(lambda _m, args, _out, handed=handed: handed.append(args[3]))
        out = model(batch)
        handle.remove()
        losses = model._losses(batch, out)
        assert "attention" in losses and out["estimate"].attention.requires_grad
        if fuse:
            mask = batch.neighbour_mask
            torch.testing.assert_close(handed[0][mask], out["estimate"].attention)
        else:
            assert handed[0] is None
            expected = model.fuser(out["ego"], handed_neighbours(model, batch, out), batch.neighbour_mask)
            torch.testing.assert_close(out["fused"], expected)


def handed_neighbours(model, batch, out) -> torch.Tensor:
    """The neighbours' slots as the pipeline fills them: the estimated feature of each present link."""
    mask = batch.neighbour_mask
    neighbours = out["ego"].new_zeros(*mask.shape, *out["ego"].shape[1:])
    return neighbours.index_put((mask,), out["estimate"].feature)
