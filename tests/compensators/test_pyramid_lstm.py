"""The pyramid conv-LSTM cell against an independently written conv-LSTM."""

import pytest
import torch
import torch.nn.functional as F

from latcoop.components.compensators.pyramid_lstm import PyramidConv, PyramidConvLSTMCell
from latcoop.core.errors import ConfigError


def reference_conv_lstm(x, h, c, w_x, w_h, bias):
    """Textbook conv-LSTM (Shi et al. 2015, no peepholes) with separate input/hidden convs."""
    hid = h.shape[1]
    z = F.conv2d(x, w_x, padding=w_x.shape[-1] // 2) + F.conv2d(h, w_h, padding=w_h.shape[-1] // 2)
    z = z + bias.view(1, -1, 1, 1)
    i = torch.sigmoid(z[:, :hid])
    f = torch.sigmoid(z[:, hid : 2 * hid])
    o = torch.sigmoid(z[:, 2 * hid : 3 * hid])
    g = torch.tanh(z[:, 3 * hid :])
    c_new = f * c + i * g
    return o * torch.tanh(c_new), c_new


def test_single_scale_equals_plain_conv_lstm():
    torch.manual_seed(0)
    cin, hid = 5, 6
    cell = PyramidConvLSTMCell(cin, hid, scales=1, kernel_size=3)
    with torch.no_grad():  # non-trivial bias so the gate order matters
        cell.gates.bias.copy_(torch.randn(4 * hid))
    weight = cell.gates.convs[0].weight  # [4*hid, cin+hid, 3, 3]
    w_x, w_h = weight[:, :cin], weight[:, cin:]
    x_seq = torch.randn(4, 2, cin, 7, 9)
    state = None
    h = c = torch.zeros(2, hid, 7, 9)
    for x in x_seq:
        state = cell(x, state)
        h, c = reference_conv_lstm(x, h, c, w_x, w_h, cell.gates.bias)
        torch.testing.assert_close(state[0], h, atol=1e-6, rtol=1e-5)
        torch.testing.assert_close(state[1], c, atol=1e-6, rtol=1e-5)


def test_biases_initialised_forget_one():
    cell = PyramidConvLSTMCell(3, 4, scales=3)
    bias = cell.gates.bias
    assert torch.equal(bias[4:8], torch.ones(4))
    assert torch.equal(bias[:4], torch.zeros(4)) and torch.equal(bias[8:], torch.zeros(8))
    # only the full-resolution conv has a bias, so each gate has exactly one
    assert [conv.bias is not None for conv in cell.gates.convs] == [True, False, False]


def test_output_gate_reads_hidden_state():
    """With x fixed, changing h must change o (the release's o = sigma(V_o x) would not)."""
    torch.manual_seed(1)
    cell = PyramidConvLSTMCell(2, 3, scales=1)
    x = torch.randn(1, 2, 5, 5)
    c = torch.randn(1, 3, 5, 5)
    h1, h2 = torch.randn(1, 3, 5, 5), torch.randn(1, 3, 5, 5)
    # o = h' / tanh(c'); c' depends on h through i, f, g too, so compare the gate directly
    o1 = cell.gates(torch.cat([x, h1], 1))[:, 6:9]
    o2 = cell.gates(torch.cat([x, h2], 1))[:, 6:9]
    assert not torch.allclose(o1, o2)
    out, _ = cell(x, (h1, c))
    assert out.shape == (1, 3, 5, 5)


def test_pyramid_conv_sums_upsampled_coarse_convs():
    torch.manual_seed(2)
    block = PyramidConv(3, 4, scales=3)
    x = torch.randn(2, 3, 8, 8)
    expected = block.convs[0](x)
    for s in (1, 2):
        coarse = F.conv2d(F.avg_pool2d(x, 2**s), block.convs[s].weight, padding=1)
        expected = expected + F.interpolate(coarse, size=(8, 8), mode="bilinear", align_corners=False)
    torch.testing.assert_close(block(x), expected)
    assert block(torch.randn(1, 3, 7, 5)).shape == (1, 4, 7, 5)  # odd grids keep their size


def test_bad_scales_and_kernel_raise_config_errors():
    with pytest.raises(ConfigError, match="scales"):
        PyramidConvLSTMCell(2, 2, scales=0)
    with pytest.raises(ConfigError, match="odd kernel"):
        PyramidConvLSTMCell(2, 2, kernel_size=2)
