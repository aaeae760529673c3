"""early: max over the ego's and present neighbours' occupancy grids."""

from __future__ import annotations

import pytest
import torch

from latcoop.core.errors import ConfigError


def test_merges_present_grids_only(build_fuser):
    fuser = build_fuser("early")
    assert fuser.stage == "input"
    gen = torch.Generator().manual_seed(0)
    ego = (torch.rand(2, 3, 8, 8, generator=gen) > 0.8).float()
    neighbours = (torch.rand(2, 3, 3, 8, 8, generator=gen) > 0.8).float()
    mask = torch.tensor([[True, False, True], [False, False, False]])
    garbage = torch.where(mask[:, :, None, None, None], neighbours, torch.full_like(neighbours, 7.0))
    merged = fuser(ego, garbage, mask)
    expected = torch.stack([(ego[0] + neighbours[0, 0] + neighbours[0, 2]).clamp(max=1), ego[1]])
    assert torch.equal(merged, expected)
    assert torch.equal(fuser(ego, neighbours[:, :0], mask[:, :0]), ego)


def test_shape_errors(build_fuser):
    fuser = build_fuser("early")
    with pytest.raises(ConfigError, match=r"\[2, 3, 8, 8\].*\[2, 1, 4, 8, 8\]"):
        fuser(torch.zeros(2, 3, 8, 8), torch.zeros(2, 1, 4, 8, 8), torch.ones(2, 1, dtype=torch.bool))
    with pytest.raises(ConfigError, match="mask"):
        fuser(torch.zeros(2, 3, 8, 8), torch.zeros(2, 1, 3, 8, 8), torch.ones(2, 2, dtype=torch.bool))
