"""single, max, mean, sum, cat against direct per-sample reference loops."""

from __future__ import annotations

import pytest
import torch


def present_agents(ego, neighbours, mask, i):
    """Sample i's present agents as a list of [C, h, w] maps, ego first (the naive oracle)."""
    return [ego[i]] + [neighbours[i, j] for j in range(mask.shape[1]) if mask[i, j]]


@pytest.mark.parametrize(
    "name, reduce",
    [
        ("max", lambda maps: torch.stack(maps).max(dim=0).values),
        ("sum", lambda maps: sum(maps[1:], maps[0])),
        ("mean", lambda maps: sum(maps[1:], maps[0]) / len(maps)),
    ],
)
def test_reductions_match_reference(name, reduce, build_fuser, make_inputs):
    fuser = build_fuser(name)
    ego, neighbours, mask = make_inputs(b=4, seed=3)
    out = fuser(ego, neighbours, mask)
    expected = torch.stack([reduce(present_agents(ego, neighbours, mask, i)) for i in range(4)])
    torch.testing.assert_close(out, expected)


def test_single_ignores_neighbours(build_fuser, make_inputs):
    fuser = build_fuser("single")
    ego, neighbours, mask = make_inputs()
    assert torch.equal(fuser(ego, neighbours, mask), ego)
    assert torch.equal(fuser(ego, neighbours * 100 + 1, torch.ones_like(mask)), ego)


def test_cat_matches_reference(build_fuser, make_inputs):
    fuser = build_fuser("cat")
    ego, neighbours, mask = make_inputs(seed=5)
    out = fuser(ego, neighbours, mask)
    weight = fuser.mix.weight[:, :, 0, 0]
    for i in range(ego.shape[0]):
        others = present_agents(ego, neighbours, mask, i)[1:]
        pooled = torch.stack(others).mean(0) if others else torch.zeros_like(ego[i])
        stacked = torch.cat([ego[i], pooled])  # [2C, h, w]
        expected = torch.relu(torch.einsum("oc,chw->ohw", weight, stacked) + fuser.mix.bias[:, None, None])
        torch.testing.assert_close(out[i], expected)
