"""A small U-Net over stacked feature maps (the estimators of ``bev_flow``)."""

from __future__ import annotations

import torch
from torch import Tensor, nn

from latcoop.core.resample import upsample_bilinear


def conv_block(in_channels: int, out_channels: int, stride: int = 1) -> nn.Sequential:
    """Two 3x3 convolutions, each with batch norm and a leaky ReLU, the first with ``stride``.
    (Without the norms the estimator's regression trained several times slower: the received
    maps' scale is the encoder's, not one the estimator chose.)"""
    return nn.Sequential(
        nn.Conv2d(in_channels, out_channels, 3, stride=stride, padding=1, bias=False),
        nn.BatchNorm2d(out_channels),
        nn.LeakyReLU(0.1, inplace=True),
        nn.Conv2d(out_channels, out_channels, 3, padding=1, bias=False),
        nn.BatchNorm2d(out_channels),
        nn.LeakyReLU(0.1, inplace=True),
    )


class UNet(nn.Module):
    """``inputs`` channels -> ``width`` channels at the input's resolution, through ``levels``
    stride-2 levels (level l has ``width * (l + 2) / 2`` channels) and skip connections."""

    def __init__(self, inputs: int, width: int, levels: int) -> None:
        super().__init__()
        widths = [width * (level + 2) // 2 for level in range(levels + 1)]
        self.inputs = conv_block(inputs, width)
        self.down = nn.ModuleList(conv_block(widths[i], widths[i + 1], stride=2) for i in range(levels))
        self.up = nn.ModuleList(
            nn.Sequential(nn.Conv2d(widths[i + 1] + widths[i], widths[i], 3, padding=1, bias=False),
                          nn.BatchNorm2d(widths[i]), nn.LeakyReLU(0.1, inplace=True))
            for i in range(levels)
        )

    def forward(self, x: Tensor) -> Tensor:
        return run_unet(self.inputs, self.down, self.up, x)


def run_unet(inputs: nn.Module, down: nn.ModuleList, up: nn.ModuleList, x: Tensor) -> Tensor:
    """The U-Net pass: ``inputs``, the stride-2 ``down`` levels, then back up through ``up``
    (bilinear upsampling and the skip of each level); ``direct`` runs its own blocks through it."""
    skips = [inputs(x)]
    for level in down:
        skips.append(level(skips[-1]))
    x = skips.pop()
    for block, skip in zip(reversed(up), reversed(skips), strict=True):
        x = upsample_bilinear(x, skip.shape[-2:])
        x = block(torch.cat([x, skip], dim=1))
    return x
