"""The pyramid conv-LSTM cell of SyncNet (paper Sec. 3.2, Fig. 5a).

An LSTM whose matrix products ``W x + U h`` are replaced by a multi-scale ("local-to-global")
convolution block: the concatenation ``[x, h]`` is average-pooled to 1, 1/2, 1/4, ... of its
resolution, convolved at each scale, upsampled back and summed. One conv over ``[x, h]`` equals
``w(x) + u(h)`` (the paper's two maps), because convolution is linear. ``scales = 1`` is the
plain conv-LSTM (the paper's single-scale ablation).
"""

from __future__ import annotations

from typing import Optional

import torch
from torch import Tensor, nn

from latcoop.core.errors import ConfigError
from latcoop.core.resample import avg_pool, upsample_bilinear

LSTMState = tuple[Tensor, Tensor]


class PyramidConv(nn.Module):
    """Multi-resolution convolution: ``sum_s up_s(conv_s(pool_{2^s}(x)))`` for ``s < scales``."""

    def __init__(self, in_channels: int, out_channels: int, scales: int = 3, kernel_size: int = 3) -> None:
        super().__init__()
        if scales < 1:
            raise ConfigError(
                f"compensator.scales={scales}: the pyramid needs at least 1 scale (1 = plain conv-LSTM)."
            )
        if kernel_size < 1 or kernel_size % 2 == 0:
            raise ConfigError(
                f"compensator.kernel_size={kernel_size}: use an odd kernel (1, 3, 5, ...) so the gates keep "
                "the feature map's size."
            )
        # Only the full-resolution conv carries the bias, so each gate has exactly one bias term.
        self.convs = nn.ModuleList(
            nn.Conv2d(in_channels, out_channels, kernel_size, padding=kernel_size // 2, bias=(s == 0))
            for s in range(scales)
        )

    @property
    def bias(self) -> Tensor:
        return self.convs[0].bias

    def forward(self, x: Tensor) -> Tensor:
        size = x.shape[-2:]
        out = self.convs[0](x)
        for s, conv in enumerate(self.convs[1:], start=1):
            # ceil_mode keeps odd grids working; coarse scales see the global context.
            coarse = conv(avg_pool(x, 2**s))
            out = out + upsample_bilinear(coarse, size)
        return out


class PyramidConvLSTMCell(nn.Module):
    """One LSTM step on feature maps.

    ``i, f, o = sigmoid(.), g = tanh(.)`` of ``P([x, h])`` (P the pyramid conv),
    ``c' = f * c + i * g``, ``h' = o * tanh(c')``. Every gate, the output gate included, reads both
    the input and the hidden state. Gate biases start at 0, the forget gate's at 1 (remember by
    default).
    """

    def __init__(
        self, input_channels: int, hidden_channels: int, scales: int = 3, kernel_size: int = 3
    ) -> None:
        super().__init__()
        self.input_channels = input_channels
        self.hidden_channels = hidden_channels
        self.gates = PyramidConv(input_channels + hidden_channels, 4 * hidden_channels, scales, kernel_size)
        with torch.no_grad():
            bias = self.gates.bias
            bias.zero_()
            bias[hidden_channels : 2 * hidden_channels] = 1.0  # gate order: i, f, o, g

    def initial_state(self, x: Tensor) -> LSTMState:
        """Zero hidden and cell state matching ``x`` [E, Cin, h, w]."""
        zeros = x.new_zeros(x.shape[0], self.hidden_channels, *x.shape[-2:])
        return zeros, zeros

    def forward(self, x: Tensor, state: Optional[LSTMState] = None) -> LSTMState:
        """Advance one step: ``x`` [E, Cin, h, w], ``state`` (h, c) each [E, hidden, h, w] or None."""
        hidden, cell = self.initial_state(x) if state is None else state
        i, f, o, g = self.gates(torch.cat([x, hidden], dim=1)).chunk(4, dim=1)
        cell = torch.sigmoid(f) * cell + torch.sigmoid(i) * torch.tanh(g)
        hidden = torch.sigmoid(o) * torch.tanh(cell)
        return hidden, cell
