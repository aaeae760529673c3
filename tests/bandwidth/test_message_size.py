"""Bytes per message against hand counts and against the tensors a built model actually sends."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from helpers import compose_config

from latcoop.cli.main import config_groups
from latcoop.core.errors import ConfigError
from latcoop.data.world.voxels import pack
from latcoop.latency.message_size import feature_message_bytes, grid_message_bytes, message_bytes
from latcoop.run.build import build_model

# (overrides, bytes counted by hand). Default world: 128 x 128 x 8 cells; CPU encoder: C = 64 at
# stride 4 (32 x 32); tiny world: 64 x 64 x 4 (16 x 16 features); the paper: 256 x 256 x 13, C = 256,
# c = 2, stride 8 (64 channels of 32 x 32, SyncNet's message).
HAND_COUNTS = [
    ([], 64 * 32 * 32 * 4),
    (["encoder.compression=1"], 32 * 32 * 32 * 4),
    (["encoder.compression=2"], 16 * 32 * 32 * 4),
    (["encoder.precision=float16"], 64 * 32 * 32 * 2),
    (["encoder.precision=int8"], 64 * 32 * 32 * 1 + 64 * 4),  # + one float32 scale per channel
    (["encoder.compression=2", "encoder.precision=int8"], 16 * 32 * 32 + 16 * 4),
    (["fuser=v2vnet", "encoder.compression=3"], 8 * 32 * 32 * 4),
    (["data=tiny"], 64 * 16 * 16 * 4),
    (["data=paper_grid", "encoder=bev_unet_paper"], 64 * 32 * 32 * 4),
    (["fuser=early"], 8 * 128 * 128 // 8),  # bit-packed grid, whatever the compression
    (["fuser=early", "encoder.compression=2", "encoder.precision=int8"], 8 * 128 * 128 // 8),
    (["fuser=late"], 64 * 6 * 4),  # head.max_detections slots of (x, y, l, w, yaw, score) float32
    (["fuser=single"], 0),  # sends nothing
]


@pytest.mark.parametrize(("overrides", "expected"), HAND_COUNTS, ids=[" ".join(o) or "default" for o, _ in HAND_COUNTS])
def test_bytes_match_a_hand_count(overrides, expected, tmp_path):
    assert message_bytes(compose_config(overrides, tmp_path)) == expected


def test_every_fuser_option_states_its_message_size(tmp_path):
    for fuser in config_groups()["fuser"]:
        size = message_bytes(compose_config([f"fuser={fuser}"], tmp_path))
        assert isinstance(size, int) and size >= 0, fuser


def _sent_feature_bytes(encoder: torch.nn.Module, bev: torch.Tensor) -> int:
    """An independent count: the message tensor the encoder produces, at the wire's dtype, plus headers."""
    x = encoder.stem(bev)
    for stage in encoder.stages:
        x = stage(x)
    message = encoder.compress(x)[0]  # one agent's message [C', h, w]
    if encoder.precision == "float32":
        return message.numel() * message.element_size()
    if encoder.precision == "float16":
        wire = message.to(torch.float16)
        return wire.numel() * wire.element_size()
    scales = message.abs().amax(dim=(1, 2)).to(torch.float32)  # the header: one scale per channel
    values = torch.round(message / scales.clamp_min(1e-12)[:, None, None] * 127).to(torch.int8)
    return values.numel() * values.element_size() + scales.numel() * scales.element_size()


@pytest.mark.parametrize("precision", ["float32", "float16", "int8"])
@pytest.mark.parametrize("compression", [0, 1, 2])
@pytest.mark.parametrize("fuser", ["disconet", "attention"])
def test_feature_bytes_equal_the_sent_tensor(fuser, compression, precision, tmp_path):
    cfg = compose_config(["data=tiny", f"fuser={fuser}", f"encoder.compression={compression}", f"encoder.precision={precision}"], tmp_path)
    model = build_model(cfg).eval()
    cells = 64
    with torch.no_grad():
        sent = _sent_feature_bytes(model.encoder, (torch.rand(1, 4, cells, cells) > 0.8).float())
    assert message_bytes(cfg) == sent


def test_early_bytes_equal_the_packed_grid(tmp_path):
    cfg = compose_config(["data=tiny", "fuser=early"], tmp_path)
    grid = np.random.default_rng(0).random((4, 64, 64)) > 0.8
    assert message_bytes(cfg) == pack(grid).nbytes
    # a grid whose bit count is no multiple of 8 is padded to whole bytes, as np.packbits does
    assert grid_message_bytes(13, 3, 3) == pack(np.zeros((13, 3, 3), dtype=bool)).nbytes == 15


def test_late_bytes_equal_a_full_box_packet(tmp_path):
    cfg = compose_config(["data=tiny", "fuser=late"], tmp_path)
    head = build_model(cfg).head
    packet = torch.zeros(head.max_detections, 5 + 1, dtype=torch.float32)  # boxes and their scores
    assert message_bytes(cfg) == packet.numel() * packet.element_size()


def test_unknown_precision_is_one_clear_line():
    with pytest.raises(ConfigError) as err:
        feature_message_bytes(16, 4, 4, "int4")
    message = str(err.value)
    assert "\n" not in message and "encoder.precision='int4'" in message and "float16" in message
