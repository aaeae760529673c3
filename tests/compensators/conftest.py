"""Fixtures for the compensator tests: a stand-in attention network and small random inputs."""

from __future__ import annotations

import pytest
import torch
from torch import nn


class StandInAttention(nn.Module):
    """A fuser's attention network in miniature: 1x1 conv on concat(ego, candidate) -> logits [E,1,h,w]."""

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.conv = nn.Conv2d(2 * channels, 1, 1)

    def forward(self, ego: torch.Tensor, candidate: torch.Tensor) -> torch.Tensor:
        return self.conv(torch.cat([ego, candidate], dim=1))


def random_inputs(E: int = 4, k: int = 3, C: int = 8, h: int = 8, w: int = 8, seed: int = 0):
    generator = torch.Generator().manual_seed(seed)
    history = torch.randn(E, k, C, h, w, generator=generator)
    ego = torch.randn(E, C, h, w, generator=generator)
    return history, ego


@pytest.fixture
def attention_net():
    """The StandInAttention class (call it with the channel count)."""
    return StandInAttention


@pytest.fixture
def make_inputs():
    """random_inputs(E, k, C, h, w, seed) -> (history [E,k,C,h,w], ego [E,C,h,w])."""
    return random_inputs
