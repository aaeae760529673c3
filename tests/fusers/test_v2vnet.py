"""v2vnet against a naive per-sample, per-agent message-passing loop."""

from __future__ import annotations

import pytest
import torch

from latcoop.core.errors import ConfigError


def reference(fuser, ego, neighbours, mask):
    """Message passing written with explicit loops over samples, agents and rounds."""
    outputs = []
    for i in range(ego.shape[0]):
        states = [ego[i]] + [neighbours[i, j] for j in range(mask.shape[1]) if mask[i, j]]
        for _ in range(fuser.rounds):
            new = []
            for a, s in enumerate(states):
                others = [t for b, t in enumerate(states) if b != a]
                message = torch.stack(others).mean(0) if others else torch.zeros_like(s)
                new.append(fuser.gru(message[None], s[None])[0])
            states = new
        outputs.append(states[0])
    return torch.stack(outputs)


def test_matches_naive_reference(build_fuser, make_inputs):
    torch.manual_seed(0)
    fuser = build_fuser("v2vnet", rounds=2)
    ego, neighbours, mask = make_inputs(seed=7)
    with torch.no_grad():
        torch.testing.assert_close(fuser(ego, neighbours, mask), reference(fuser, ego, neighbours, mask))


def test_rounds_change_the_result(build_fuser, make_inputs):
    torch.manual_seed(0)
    one = build_fuser("v2vnet", rounds=1)
    three = build_fuser("v2vnet", rounds=3)
    three.load_state_dict(one.state_dict())
    ego, neighbours, mask = make_inputs()
    assert not torch.allclose(one(ego, neighbours, mask), three(ego, neighbours, mask))


def test_bad_arguments(build_fuser):
    with pytest.raises(ConfigError, match="rounds"):
        build_fuser("v2vnet", rounds=0)
    with pytest.raises(ConfigError, match="kernel_size"):
        build_fuser("v2vnet", kernel_size=2)
