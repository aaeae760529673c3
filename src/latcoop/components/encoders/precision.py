"""The numeric precision of a message on the wire: float32 (as computed), float16 or int8."""

from __future__ import annotations

import torch
from torch import Tensor, nn

from latcoop.latency.message_size import check_precision

# The largest finite float16: a float16 message saturates there instead of turning into inf.
FLOAT16_MAX = 65504.0
# Symmetric int8 levels: -127..127 (-128 left out so that the range is symmetric about 0).
INT8_LEVELS = 127


class MessagePrecision(nn.Module):
    """Rounds a message ``[N, C, ...]`` to what the receiver gets back at ``precision``.

    - ``float32``: the input itself (bit-identical, no copy).
    - ``float16``: cast to float16 (saturating at +-65504) and back.
    - ``int8``: per message and channel a scale ``s = max |x| / 127`` (sent as float32 beside the
      message, see ``latcoop.latency.message_size``), values ``round(x / s)`` clamped to [-127, 127], times
      ``s``; the error per value is at most ``s / 2``.

    Rounding has no useful gradient, so training uses the straight-through estimator: the forward
    pass returns the rounded message, the backward pass treats rounding as the identity. The
    module has no parameters and no state (checkpoints do not change).
    """

    def __init__(self, precision: str = "float32") -> None:
        super().__init__()
        self.precision = check_precision(precision)

    def forward(self, message: Tensor) -> Tensor:
        if self.precision == "float32":
            return message
        with torch.no_grad():
            rounded = self.round(message)
        # straight-through: the value of `rounded` exactly (x - x is 0), the gradient of `message`
        return rounded + (message - message.detach())

    def round(self, message: Tensor) -> Tensor:
        """The message as the receiver decodes it (no gradient)."""
        if self.precision == "float16":
            return message.clamp(-FLOAT16_MAX, FLOAT16_MAX).to(torch.float16).to(message.dtype)
        dims = tuple(range(2, message.dim()))  # one scale per (message, channel)
        scale = message.abs().amax(dim=dims, keepdim=True) / INT8_LEVELS
        # an all-zero channel has scale 0: divide by 1 instead, its values stay 0
        safe = torch.where(scale > 0, scale, torch.ones_like(scale))
        return (message / safe).round().clamp(-INT8_LEVELS, INT8_LEVELS) * scale

    def extra_repr(self) -> str:
        return f"precision={self.precision}"
