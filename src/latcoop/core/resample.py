"""Bilinear upsampling and average pooling of feature maps as two small matrix products.

Both are separable linear maps: ``F.interpolate(x, size, mode="bilinear", align_corners=False)``
is ``U_h @ x @ U_w^T`` and ``F.avg_pool2d(x, k, ceil_mode=True)`` is ``P_h @ x @ P_w^T``, with
``U`` and ``P`` the one-axis maps (built from torch's own one-axis operators, so the weights and
the edge rules are torch's). The same numbers up to float rounding, but on the CPU much faster,
backward above all: torch's ``upsample_bilinear2d_backward`` and ``avg_pool2d_backward`` kernels
were 13 % of a SyncNet stage-2 step, where the pyramid conv-LSTM upsamples and pools at every
step (``research/probes/stage2_speed.py --profile``; docs/results/findings.md).
"""

from __future__ import annotations

from functools import lru_cache

import torch
import torch.nn.functional as F
from torch import Tensor


@lru_cache(maxsize=64)
def _upsample_matrix(n_in: int, n_out: int, dtype: torch.dtype, device: torch.device) -> Tensor:
    """[n_out, n_in]: one axis of bilinear interpolation (align_corners=False)."""
    return _axis_map(lambda eye: F.interpolate(eye, size=n_out, mode="linear", align_corners=False), n_in, dtype, device)


@lru_cache(maxsize=64)
def _pool_matrix(n_in: int, kernel: int, dtype: torch.dtype, device: torch.device) -> Tensor:
    """[ceil(n_in / kernel), n_in]: one axis of average pooling (stride = kernel, ceil_mode)."""
    return _axis_map(lambda eye: F.avg_pool1d(eye, kernel, ceil_mode=True), n_in, dtype, device)


def _axis_map(one_axis, n_in: int, dtype: torch.dtype, device: torch.device) -> Tensor:
    """The matrix [n_out, n_in] of a linear one-axis operator, applied to the unit vectors in float64.
    Built outside inference mode and autocast: it is cached and reused by training steps."""
    with torch.inference_mode(False), torch.autocast("cpu", enabled=False), torch.no_grad():
        eye = torch.eye(n_in, dtype=torch.float64).view(n_in, 1, n_in)
        return one_axis(eye).view(n_in, -1).T.to(device, dtype).contiguous()


def upsample_bilinear(x: Tensor, size: tuple[int, int]) -> Tensor:
    """``F.interpolate(x, size=size, mode="bilinear", align_corners=False)`` for x [..., h, w]."""
    (h, w), (out_h, out_w) = x.shape[-2:], tuple(size)
    if (h, w) == (out_h, out_w):
        return x
    rows = _upsample_matrix(h, out_h, x.dtype, x.device)
    columns = _upsample_matrix(w, out_w, x.dtype, x.device)
    return rows @ x @ columns.T


def avg_pool(x: Tensor, kernel: int) -> Tensor:
    """``F.avg_pool2d(x, kernel, ceil_mode=True)`` for x [..., h, w] (the last windows may be partial)."""
    if kernel == 1:
        return x
    h, w = x.shape[-2:]
    return _pool_matrix(h, kernel, x.dtype, x.device) @ x @ _pool_matrix(w, kernel, x.dtype, x.device).T
