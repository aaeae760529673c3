"""disconet: softmax weights over present agents, precomputed attention, a naive oracle."""

from __future__ import annotations

import pytest
import torch

from latcoop.core.errors import ConfigError


@pytest.fixture
def fuser(build_fuser):
    torch.manual_seed(1)
    return build_fuser("disconet").eval()


def test_has_attention_function(fuser, make_inputs):
    assert fuser.has_attention
    ego, neighbours, _ = make_inputs()
    logits = fuser.attention(ego, neighbours[:, 0])
    assert logits.shape == (3, 1, 5, 6)
    with pytest.raises(ConfigError, match=r"\[3, 8, 5, 6\].*\[3, 8, 5, 5\]"):
        fuser.attention(ego, neighbours[:, 0, :, :, :5])


def test_weights_sum_to_one_over_present_agents(fuser, make_inputs):
    ego, neighbours, mask = make_inputs(seed=2)
    weights = fuser.weights(ego, neighbours, mask)
    assert weights.shape == (3, 5, 1, 5, 6)
    torch.testing.assert_close(weights.sum(dim=1), torch.ones(3, 1, 5, 6))
    assert torch.all(weights[:, 1:][~mask] == 0)
    assert torch.all(weights[:, 0] > 0)
    # an ego alone keeps all the weight, so fused == ego
    torch.testing.assert_close(fuser(ego, neighbours, mask)[1], ego[1])


def test_matches_naive_reference(fuser, make_inputs):
    ego, neighbours, mask = make_inputs(seed=4)
    out = fuser(ego, neighbours, mask)
    with torch.no_grad():
        for i in range(3):
            maps = [ego[i]] + [neighbours[i, j] for j in range(4) if mask[i, j]]
            logits = torch.stack([fuser.net(torch.cat([ego[i], m])[None])[0] for m in maps])  # [A, 1, h, w]
            w = torch.exp(logits - logits.max(0).values)
            w = w / w.sum(0)
            expected = (w * torch.stack(maps)).sum(0)
            torch.testing.assert_close(out[i], expected)


def test_precomputed_attention_is_used(fuser, make_inputs):
    ego, neighbours, mask = make_inputs(seed=6)
    given = torch.randn(3, 4, 1, 5, 6)
    weights = fuser.weights(ego, neighbours, mask, attention=given)
    ego_logit = fuser.attention(ego, ego)
    logits = torch.cat([ego_logit[:, None], given.masked_fill(~mask[:, :, None, None, None], -torch.inf)], 1)
    torch.testing.assert_close(weights, torch.softmax(logits, dim=1))
    # huge logits for link (0, 0) make the fused map that neighbour's feature
    given[0, 0] = 1e4
    fused = fuser(ego, neighbours, mask, attention=given)
    torch.testing.assert_close(fused[0], neighbours[0, 0])
    # the attention passed in, not the features, decides: equal logits to the recomputed ones agree
    recomputed = torch.full((3, 4, 1, 5, 6), -1.0)
    recomputed[mask] = fuser.attention(ego[:, None].expand(-1, 4, -1, -1, -1)[mask], neighbours[mask])
    torch.testing.assert_close(
        fuser(ego, neighbours, mask, attention=recomputed), fuser(ego, neighbours, mask)
    )


def test_bad_hidden_widths(build_fuser):
    with pytest.raises(ConfigError, match="hidden"):
        from latcoop.components.fusers.disconet import DiscoNetFuser

        DiscoNetFuser(channels=8, hidden=[])
