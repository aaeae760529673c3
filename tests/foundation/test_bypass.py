"""model.bypass_compensator: the same weights with the compensator left out (what it adds itself)."""

from __future__ import annotations

import pytest
import torch
from helpers import compose_config
from test_wiring import BASE, first_batch

from latcoop.core.errors import ConfigError
from latcoop.run.build import build_model
from latcoop.run.fit_config import check_no_bypass

LATE_LINKS = [*BASE, "fuser=disconet", "channel=fixed", "channel.tau=3"]


def detections(model, batch):
    with torch.no_grad():
        return model.eval().detect(batch)


def head_output(model, batch) -> torch.Tensor:
    """The head's raw maps, concatenated (an untrained head detects nothing to compare)."""
    with torch.no_grad():
        raw = model.eval()(batch)["raw"]
    return torch.cat([raw[key].flatten() for key in sorted(raw)])


@pytest.mark.parametrize("compensator", ["bev_flow", "direct", "syncnet"])
def test_bypassed_equals_none_with_the_same_weights(compensator, tmp_path):
    """A compensator that changes the message (random last layers), bypassed, detects exactly as the
    detector with compensator=none and the same encoder, fuser and head weights."""
    model = build_model(compose_config([*LATE_LINKS, f"compensator={compensator}"], tmp_path))
    with torch.no_grad():
        for p in model.compensator.parameters():
            p.add_(0.3 * torch.randn_like(p))
    bypassed = build_model(compose_config([*LATE_LINKS, f"compensator={compensator}", "model.bypass_compensator=true"], tmp_path))
    bypassed.load_state_dict(model.state_dict())
    plain = build_model(compose_config([*LATE_LINKS, "compensator=none"], tmp_path))
    plain.load_state_dict({k: v for k, v in model.state_dict().items() if not k.startswith("compensator.")})
    batch = first_batch(compose_config(LATE_LINKS, tmp_path))
    with_it, without, reference = head_output(model, batch), head_output(bypassed, batch), head_output(plain, batch)
    assert torch.equal(without, reference)
    assert not torch.allclose(with_it, reference)  # the compensator did change something


def test_bypassed_kalman_is_plain_late_fusion(tmp_path):
    late = [*BASE, "fuser=late", "channel=fixed", "channel.tau=3"]
    batch = first_batch(compose_config(late, tmp_path))
    plain = build_model(compose_config([*late, "compensator=none"], tmp_path))
    bypassed = build_model(compose_config([*late, "compensator=kalman", "model.bypass_compensator=true"], tmp_path))
    bypassed.load_state_dict(plain.state_dict())
    a, b = detections(plain, batch), detections(bypassed, batch)
    assert torch.equal(a.boxes, b.boxes) and torch.equal(a.mask, b.mask)


def test_nothing_to_bypass_and_fit_refuse_in_one_line(tmp_path):
    with pytest.raises(ConfigError, match="nothing to bypass"):
        build_model(compose_config([*LATE_LINKS, "compensator=none", "model.bypass_compensator=true"], tmp_path))
    with pytest.raises(ConfigError, match="for evaluating a checkpoint"):
        check_no_bypass(compose_config([*LATE_LINKS, "compensator=bev_flow", "model.bypass_compensator=true"], tmp_path))


def test_the_sender_source_trains_through_the_pipeline(tmp_path):
    """bev_flow source=grid with DiscoNet: each sender's grids reach its velocity net, and the motion
    loss (here on a hand-made forward motion) gives every sender parameter a gradient."""
    overrides = [*LATE_LINKS, "compensator=bev_flow", "compensator.source=grid", "model.motion_weight=1.0"]
    model = build_model(compose_config(overrides, tmp_path))
    with torch.no_grad():
        torch.nn.init.normal_(model.compensator.sender.out.weight, std=0.1)
    batch = first_batch(compose_config(LATE_LINKS, tmp_path))
    b, j, _, _, h, w = batch.history_bev.shape
    batch.forward_motion = torch.zeros(b, j, 3, h, w)
    batch.forward_motion[:, :, 0] = 3.0  # every cell moves 3 m along x
    batch.forward_motion[:, :, 2] = 1.0
    losses = model._losses(batch, model(batch))
    losses["motion"].backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in model.compensator.sender.parameters())
