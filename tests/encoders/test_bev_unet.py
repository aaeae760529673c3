"""bev_unet: shapes, skips, compression, validation, batch independence, gradients, YAML presets."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf

from latcoop.components.encoders.bev_unet import BevUNetEncoder
from latcoop.core.errors import ConfigError
from latcoop.core.records import EncoderOutput

CONF = Path(__file__).resolve().parents[2] / "conf" / "encoder"


def tiny(**overrides) -> BevUNetEncoder:
    args = dict(in_channels=3, widths=[4, 8, 8], channels=16, compression=0)
    args.update(overrides)
    return BevUNetEncoder(**args)


def test_feature_and_skip_shapes():
    encoder = tiny()
    out = encoder(torch.rand(2, 3, 32, 48))
    assert isinstance(out, EncoderOutput)
    assert out.feature.shape == (2, 16, 4, 6)
    assert [tuple(s.shape) for s in out.skips] == [(2, 4, 32, 48), (2, 8, 16, 24), (2, 8, 8, 12)]
    assert (encoder.in_channels, encoder.channels, encoder.widths, encoder.stride) == (3, 16, [4, 8, 8], 8)


@pytest.mark.parametrize("stride, widths", [(2, [4]), (4, [4, 8]), (16, [4, 8, 8, 16])])
def test_other_strides_add_or_remove_stages(stride, widths):
    encoder = tiny(stride=stride, widths=widths)
    out = encoder(torch.rand(2, 3, 32, 64))
    assert out.feature.shape == (2, 16, 32 // stride, 64 // stride)
    assert [tuple(s.shape) for s in out.skips] == [(2, w, 32 >> i, 64 >> i) for i, w in enumerate(widths)]
    with pytest.raises(ConfigError, match=f"divisible by encoder.stride = {stride}"):
        encoder(torch.rand(1, 3, 32 + stride // 2, 64))


def test_anchor_head_decodes_a_stride_4_collaboration_layer():
    from latcoop.components.heads.anchor import AnchorHead

    encoder = tiny(stride=4, widths=[4, 8])
    head = AnchorHead(channels=16, skip_channels=[4, 8], stride=4, range_m=16.0, cell=1.0, output_stride=1)
    out = encoder(torch.rand(2, 3, 32, 32))
    raw = head(out.feature, out.skips)
    assert raw["cls"].shape[-1] == 32  # anchors at every one of the 32 cells


def test_every_layer_is_conv_bn_relu():
    encoder = tiny(compression=1)
    convs = [m for m in encoder.modules() if isinstance(m, torch.nn.Conv2d)]
    bns = [m for m in encoder.modules() if isinstance(m, torch.nn.BatchNorm2d)]
    relus = [m for m in encoder.modules() if isinstance(m, torch.nn.ReLU)]
    assert len(convs) == len(bns) == len(relus) == 2 * 4 + 2
    strides = [m.stride[0] for m in convs]
    assert strides.count(2) == 3


def test_feature_locality_follows_stride():
    # a single occupied cell only influences collaboration cells near it (receptive field is local)
    encoder = tiny().eval()
    bev = torch.zeros(1, 3, 64, 64)
    base = encoder(bev).feature
    bev[0, :, 5, 60] = 1.0  # row 5 (y), column 60 (x)
    diff = (encoder(bev).feature - base).abs().sum(1)[0]
    rows, cols = torch.nonzero(diff > 0, as_tuple=True)
    # receptive-field radius of the 8 3x3 convs in input cells: 2 (stem) + 1+2 + 2+4 + 4+8 = 23
    assert rows.max() <= (5 + 23) // 8 and cols.min() >= (60 - 23) // 8
    assert diff[5 // 8, 60 // 8] > 0


@pytest.mark.parametrize("c", [1, 2, 3])
def test_compression_reduces_message_channels(c):
    encoder = tiny(compression=c)
    assert encoder.message_channels == 16 // 2**c
    feature = torch.rand(2, 16, 4, 4)
    message = encoder.compress(feature)
    assert message.shape == (2, 16 // 2**c, 4, 4)
    assert encoder.decompress(message).shape == feature.shape
    # the forward's feature passed through the bottleneck
    encoder.eval()
    bev = torch.rand(1, 3, 32, 32)
    x = bev
    x = encoder.stem(x)
    for stage in encoder.stages:
        x = stage(x)
    torch.testing.assert_close(encoder(bev).feature, encoder.decompress(encoder.compress(x)))


def test_no_compression_is_identity():
    encoder = tiny(compression=0)
    feature = torch.rand(2, 16, 4, 4)
    assert encoder.message_channels == 16
    assert torch.equal(encoder.decompress(encoder.compress(feature)), feature)


@pytest.mark.parametrize(
    "shape, pattern",
    [
        ((2, 4, 32, 32), r"\[N, 3, H, W\].*\[2, 4, 32, 32\]"),
        ((2, 3, 30, 32), r"\[N, 3, H, W\].*\[2, 3, 30, 32\]"),
        ((3, 32, 32), r"\[N, 3, H, W\].*\[3, 32, 32\]"),
    ],
)
def test_bad_input_shape_names_both_shapes(shape, pattern):
    with pytest.raises(ConfigError, match=pattern):
        tiny()(torch.zeros(shape))


@pytest.mark.parametrize(
    "overrides, pattern",
    [
        ({"stride": 6}, "power-of-2 stride"),
        ({"stride": 1}, "power-of-2 stride"),
        ({"widths": [4, 8]}, "3 positive widths"),
        ({"stride": 4}, "2 positive widths"),  # stride 4 with the 3 widths of stride 8
        ({"compression": 5}, "compression=5"),
        ({"compression": -1}, "compression=-1"),
        ({"channels": 0}, "channels"),
    ],
)
def test_bad_construction(overrides, pattern):
    with pytest.raises(ConfigError, match=pattern):
        tiny(**overrides)


def test_batch_equals_separate_calls():
    # eval mode: BatchNorm uses running statistics, so samples are independent
    encoder = tiny(compression=1).eval()
    bev = (torch.rand(3, 3, 16, 16) > 0.7).float()
    with torch.no_grad():
        batched = encoder(bev)
        separate = [encoder(bev[i : i + 1]) for i in range(3)]
    torch.testing.assert_close(
        batched.feature, torch.cat([s.feature for s in separate]), rtol=1e-5, atol=1e-5
    )
    for k in range(3):
        torch.testing.assert_close(
            batched.skips[k], torch.cat([s.skips[k] for s in separate]), rtol=1e-5, atol=1e-5
        )


def test_gradients_reach_all_parameters():
    encoder = tiny(compression=2).train()
    out = encoder((torch.rand(2, 3, 16, 16) > 0.5).float())
    (out.feature.square().sum() + sum(s.mean() for s in out.skips)).backward()
    for name, p in encoder.named_parameters():
        assert p.grad is not None and p.grad.abs().sum() > 0, name


@pytest.mark.parametrize("preset", ["bev_unet", "bev_unet_paper"])
def test_yaml_presets_fuse_at_their_stride_and_follow_the_grid_height(preset):
    # (their keys against the constructor's arguments: foundation/test_component_contract.py)
    from latcoop.core import registry
    raw = OmegaConf.load(CONF / f"{preset}.yaml")
    cfg = OmegaConf.create({"data": {"grid": {"z_cells": 13}}, "encoder": raw})
    encoder = registry.build("encoder", OmegaConf.to_container(cfg.encoder, resolve=True))
    # the CPU preset fuses at 1/4 (2 m cells on the 0.5 m grid), the paper's at 1/8 of its 0.25 m grid
    expected_stride = {"bev_unet": 4, "bev_unet_paper": 8}[preset]
    assert isinstance(encoder, BevUNetEncoder) and encoder.in_channels == 13 and encoder.stride == expected_stride
    if preset == "bev_unet_paper":
        assert (encoder.widths, encoder.channels, encoder.message_channels) == ([32, 64, 128], 256, 64)


@pytest.mark.slow
def test_paper_size_training_step():
    """The paper preset on a 256 x 256 x 13 grid: 32 x 32 x 256 collaboration layer, c = 2."""
    encoder = BevUNetEncoder(in_channels=13, widths=[32, 64, 128], channels=256, compression=2)
    optimiser = torch.optim.Adam(encoder.parameters(), lr=1e-3)
    bev = (torch.rand(2, 13, 256, 256) > 0.95).float()
    out = encoder(bev)
    assert out.feature.shape == (2, 256, 32, 32)
    assert encoder.compress(out.feature).shape == (2, 64, 32, 32)
    out.feature.mean().backward()
    # (how long this step takes is measured by benchmarks, not asserted or printed here)
    stepped = [p for p in encoder.parameters() if p.grad is not None and p.grad.any()]
    before = [p.detach().clone() for p in stepped]
    optimiser.step()
    assert stepped and all(not torch.equal(b, p) for b, p in zip(before, stepped, strict=True))


def test_module_calls_do_not_grow_with_batch():
    encoder = tiny(compression=1).eval()
    calls: dict[str, int] = {}
    for mname, module in encoder.named_modules():
        module.register_forward_hook(lambda *_, key=mname: calls.__setitem__(key, calls.get(key, 0) + 1))
    encoder(torch.rand(1, 3, 16, 16))
    single = dict(calls)
    calls.clear()
    encoder(torch.rand(5, 3, 16, 16))
    assert calls == single
