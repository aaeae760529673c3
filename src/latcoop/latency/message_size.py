"""Bytes per message: the one place that says how large what a neighbour sends per frame is.

A message is what one agent sends one other agent for one captured frame; its size follows from
the model's configuration alone, so the ``bandwidth`` channel, the test log
(``test/bytes_per_message``), results.json and ``latcoop report`` all read it from here.

- Intermediate fusion (fuser stage ``feature``): the bottleneck's message, ``channels / 2**c``
  channels of ``(cells / stride)**2`` values of ``encoder.precision`` (4, 2 or 1 bytes); int8
  adds one float32 scale per channel. The shape is known to both ends, so there is no header.
- Early fusion (``input``): the bit-packed occupancy grid, ``ceil(Z * H * W / 8)`` bytes (what
  the data stores, ``np.packbits`` of the grid).
- Late fusion (``output``): a fixed-size packet of the head's ``max_detections`` box slots, each
  ``(x, y, length, width, yaw, score)`` in float32 (empty slots carry score 0).
- A fuser that ignores its neighbours (``single``) sends nothing: 0 bytes.
"""

from __future__ import annotations

import math
from typing import Any, Optional

from omegaconf import OmegaConf

from latcoop.core.errors import ConfigError

# Bytes of one message value per ``encoder.precision``.
PRECISION_BYTES: dict[str, int] = {"float32": 4, "float16": 2, "int8": 1}
# int8 messages carry one float32 scale per channel (the receiver multiplies it back).
SCALE_BYTES = 4
# Late fusion: x, y, length, width, yaw and score per box slot, float32 each.
BOX_VALUES = 6
BOX_VALUE_BYTES = 4


def check_precision(precision: Any, key: str = "encoder.precision") -> str:
    """``precision`` if it names a known message precision, else a one-line ConfigError."""
    if precision not in PRECISION_BYTES:
        raise ConfigError(
            f"{key}={precision!r} is not a message precision; use one of {', '.join(PRECISION_BYTES)} "
            f"(e.g. {key}=float16)."
        )
    return str(precision)


def feature_message_bytes(channels: int, height: int, width: int, precision: str = "float32") -> int:
    """A feature message of ``channels`` x ``height`` x ``width`` values (plus int8's scales)."""
    check_precision(precision)
    scales = channels * SCALE_BYTES if precision == "int8" else 0
    return channels * height * width * PRECISION_BYTES[precision] + scales


def grid_message_bytes(z_cells: int, height: int, width: int) -> int:
    """A bit-packed binary occupancy grid of ``z_cells`` x ``height`` x ``width`` cells."""
    return math.ceil(z_cells * height * width / 8)


def boxes_message_bytes(max_boxes: int) -> int:
    """A packet of ``max_boxes`` box slots of float32 ``(x, y, length, width, yaw, score)``."""
    return max_boxes * BOX_VALUES * BOX_VALUE_BYTES


def message_bytes(cfg: Any) -> Optional[int]:
    """Bytes of one message of the model that the composed config ``cfg`` describes.

    Reads ``cfg.fuser`` (its registered stage), ``cfg.data.grid`` and ``cfg.encoder`` (feature
    messages) or ``cfg.head.max_detections`` (late fusion). None when the config does not say (a
    data config without ``grid.range``/``cell``/``z_cells``, an encoder config without ``channels``
    and ``stride``, a head without ``max_detections``).
    """
    from latcoop.core.contracts import check_class
    from latcoop.core.registry import REGISTRY

    fuser = REGISTRY.get("fuser", cfg.fuser.name)
    check_class("fuser", fuser, ("stage", "uses_neighbours"))  # read from the class: nothing is built yet
    if not fuser.uses_neighbours:
        return 0
    node = cfg.data.get("grid")
    grid = OmegaConf.to_container(node, resolve=True) if node is not None else {}
    if any(key not in grid for key in ("range", "cell", "z_cells")):
        return None
    cells = int(round(2 * float(grid["range"]) / float(grid["cell"])))
    stage = fuser.stage
    if stage == "input":
        return grid_message_bytes(int(grid["z_cells"]), cells, cells)
    if stage == "output":
        boxes = cfg.head.get("max_detections")
        return None if boxes is None else boxes_message_bytes(int(boxes))
    encoder = OmegaConf.to_container(cfg.encoder, resolve=True)
    if "channels" not in encoder or "stride" not in encoder:
        return None
    channels, extra = int(encoder["channels"]) // 2 ** int(encoder.get("compression", 0)), 0
    compensator = cfg.get("compensator")
    if compensator is not None and compensator.get("name") is not None:  # what a compensator adds to the message
        cls, args = REGISTRY.get("compensator", compensator.name), OmegaConf.to_container(compensator, resolve=True)
        sent = getattr(cls, "sent_channels", None)
        channels += sent(args) if sent is not None else 0
        if getattr(cls, "sends_boxes", False):  # the sender's own detections beside its features
            if cfg.head.get("max_detections") is None:
                return None
            extra = boxes_message_bytes(int(cfg.head.max_detections))
    side = cells // int(encoder["stride"])
    return feature_message_bytes(channels, side, side, encoder.get("precision", "float32")) + extra
