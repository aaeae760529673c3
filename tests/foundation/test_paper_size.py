"""The paper's model size (256 x 256 x 13 input, 256 channels at 32 x 32, c = 2) trains one step on the CPU."""

from __future__ import annotations

import pytest
import torch
from helpers import compose_config

from latcoop.run.build import build_datamodule, build_model

PAPER = ["data=random", "data.grid.cell=0.25", "data.grid.z_cells=13", "data.agents=3", "data.batch_size=1",
         "encoder=bev_unet_paper", "fuser=disconet", "compensator=syncnet", "channel=fixed", "channel.tau=2"]


@pytest.mark.slow
def test_paper_size_training_step(tmp_path):
    cfg = compose_config(PAPER, tmp_path)
    model = build_model(cfg)
    batch = next(iter(build_datamodule(cfg).train_dataloader()))
    assert tuple(batch.ego_bev.shape[1:]) == (13, 256, 256)
    optimiser = torch.optim.Adam(model.parameters(), lr=1e-4)
    out = model(batch)
    assert tuple(out["fused"].shape[1:]) == (256, 32, 32)
    assert model.encoder.message_channels == 64
    losses = model._losses(batch, out)
    losses["loss"].backward()
    optimiser.step()
    assert torch.isfinite(losses["loss"])
