"""Message precision: float32 changes nothing, float16 and int8 stay within their rounding bounds,
gradients pass straight through, and the encoder applies it in training and evaluation."""

from __future__ import annotations

import pytest
import torch

from latcoop.components.encoders.bev_unet import BevUNetEncoder
from latcoop.components.encoders.precision import FLOAT16_MAX, MessagePrecision
from latcoop.core.errors import ConfigError


def encoder(**overrides) -> BevUNetEncoder:
    torch.manual_seed(0)
    args = dict(in_channels=3, widths=[4, 8], channels=16, compression=1, stride=4)
    args.update(overrides)
    return BevUNetEncoder(**args)


def message(seed: int = 0) -> torch.Tensor:
    gen = torch.Generator().manual_seed(seed)
    # channels of very different scales, as a real message has; one channel all zero
    scale = torch.logspace(-3, 2, 8)[None, :, None, None]
    x = torch.randn(3, 8, 5, 7, generator=gen) * scale
    x[:, 3] = 0.0
    return x


def test_float32_is_the_input_itself():
    x = message()
    assert MessagePrecision("float32")(x) is x


@pytest.mark.parametrize("compression", [0, 2])
def test_float32_encoder_is_bit_identical_to_one_without_the_key(compression):
    bev = (torch.rand(2, 3, 32, 32, generator=torch.Generator().manual_seed(1)) > 0.7).float()
    old, new = encoder(compression=compression), encoder(compression=compression, precision="float32")
    assert old.state_dict().keys() == new.state_dict().keys()
    for mode in ("train", "eval"):
        getattr(old, mode)(), getattr(new, mode)()
        a, b = old(bev), new(bev)
        assert torch.equal(a.feature, b.feature) and all(torch.equal(x, y) for x, y in zip(a.skips, b.skips, strict=True))
    # and equal to the bottleneck without any rounding step (the encoder as it was before precision)
    x = new.stem(bev)
    for stage in new.stages:
        x = stage(x)
    assert torch.equal(new(bev).feature, new.decompressor(new.compressor(x)))


def test_float16_round_trip_error_is_half_an_ulp():
    x = message()
    y = MessagePrecision("float16")(x)
    assert y.dtype == x.dtype and torch.equal(y, y.half().float())  # values a float16 holds
    normal = x.abs() >= 2.0**-14  # float16's normal range: relative error <= 2**-11
    assert ((y - x).abs()[normal] <= x.abs()[normal] * 2.0**-11).all()
    assert ((y - x).abs()[~normal] <= 2.0**-25).all()  # subnormals: half of the smallest step 2**-24
    big = torch.tensor([[[[1e6, -1e6, 7.0e4]]]])
    assert MessagePrecision("float16")(big).flatten().tolist() == [FLOAT16_MAX, -FLOAT16_MAX, FLOAT16_MAX]


def test_int8_round_trip_error_is_half_a_step_per_channel():
    x = message()
    y = MessagePrecision("int8")(x)
    scale = x.abs().amax(dim=(2, 3), keepdim=True) / 127  # per message and channel
    assert ((y - x).abs() <= scale / 2 * (1 + 1e-5) + 1e-12).all()
    levels = torch.where(scale > 0, y / torch.where(scale > 0, scale, 1), 0)
    assert torch.allclose(levels, levels.round(), atol=1e-3) and levels.abs().max() <= 127 + 1e-3
    assert (y[:, 3] == 0).all()  # an all-zero channel stays zero (no division by zero)
    # the largest value of every channel is kept (it sets the scale)
    peak = x.abs().flatten(2).argmax(2)
    assert torch.allclose(y.flatten(2).gather(2, peak[..., None]), x.flatten(2).gather(2, peak[..., None]))


@pytest.mark.parametrize("precision", ["float16", "int8"])
def test_gradient_passes_straight_through(precision):
    x = message().requires_grad_(True)
    upstream = torch.randn_like(x)
    (MessagePrecision(precision)(x) * upstream).sum().backward()
    assert torch.equal(x.grad, upstream)


@pytest.mark.parametrize("precision", ["float16", "int8"])
def test_encoder_rounds_its_message_in_training_and_evaluation(precision):
    model = encoder(precision=precision)
    bev = (torch.rand(2, 3, 32, 32, generator=torch.Generator().manual_seed(2)) > 0.7).float()
    for mode in ("train", "eval"):
        getattr(model, mode)()
        with torch.no_grad():
            x = model.stem(bev)
            for stage in model.stages:
                x = stage(x)
            sent = model.compressor(x)
            expected = model.decompress(MessagePrecision(precision).round(sent))
            got = model(bev).feature  # train mode: BatchNorm uses this batch's statistics both times
        assert torch.allclose(got, expected, atol=1e-6), mode
        assert not torch.equal(model.compress(x), sent)  # the message differs from the float32 one
    # the detector learns through the rounding: every parameter gets a gradient
    model.train()
    model(bev).feature.square().sum().backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in model.parameters())


@pytest.mark.parametrize("bad", ["int4", "fp16", "", None])
def test_unknown_precision_is_a_one_line_config_error(bad):
    with pytest.raises(ConfigError) as err:
        encoder(precision=bad)
    text = str(err.value)
    assert "\n" not in text and f"encoder.precision={bad!r}" in text and "float32, float16, int8" in text
