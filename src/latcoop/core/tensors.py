"""Small tensor helpers that hold under mixed precision (``trainer.precision=bf16-mixed`` / ``16-mixed``)."""

from __future__ import annotations

import torch
from torch import Tensor


def put_rows(dest: Tensor, index: tuple[Tensor, ...], values: Tensor) -> Tensor:
    """``dest.index_put(index, values)`` (out of place) in the wider of the two dtypes.

    Under autocast a convolution's output is half precision while a map it is scattered into may
    be float32 (or the other way round); ``index_put`` refuses mixed dtypes on the CPU, where CUDA's
    autocast promotes both to the wider one. This does what CUDA does, on every device.
    """
    dtype = torch.promote_types(dest.dtype, values.dtype)
    return dest.to(dtype).index_put(index, values.to(dtype))
