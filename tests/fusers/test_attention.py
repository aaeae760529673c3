"""attention (transformer) fuser against torch.nn.MultiheadAttention run pixel by pixel."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from latcoop.core.errors import ConfigError


def test_matches_multihead_attention_per_pixel(build_fuser, make_inputs):
    torch.manual_seed(0)
    fuser = build_fuser("attention", heads=2, ff_multiplier=0)
    ego, neighbours, mask = make_inputs(h=3, w=2, seed=8)
    c = ego.shape[1]
    mha = nn.MultiheadAttention(c, num_heads=2, batch_first=True)
    with torch.no_grad():
        mha.in_proj_weight.copy_(
            torch.cat([m.weight[:, :, 0, 0] for m in (fuser.query, fuser.key, fuser.value)])
        )
        mha.in_proj_bias.copy_(torch.cat([m.bias for m in (fuser.query, fuser.key, fuser.value)]))
        mha.out_proj.weight.copy_(fuser.out.weight[:, :, 0, 0])
        mha.out_proj.bias.copy_(fuser.out.bias)
        out = fuser(ego, neighbours, mask)
        for i in range(ego.shape[0]):
            agents = torch.stack(
                [ego[i]] + [neighbours[i, j] for j in range(4) if mask[i, j]]
            )  # [A, C, h, w]
            for y in range(3):
                for x in range(2):
                    q = ego[i, :, y, x][None, None]
                    kv = agents[:, :, y, x][None]
                    expected = ego[i, :, y, x] + mha(q, kv, kv, need_weights=False)[0][0, 0]
                    torch.testing.assert_close(out[i, :, y, x], expected, rtol=1e-5, atol=1e-5)


def test_heads_must_divide_channels(build_fuser):
    with pytest.raises(ConfigError, match="heads=3.*channels=8"):
        build_fuser("attention", heads=3)
