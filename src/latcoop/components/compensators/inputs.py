"""Input checks shared by the feature-level compensators (bad shapes fail with one clear paragraph)."""

from __future__ import annotations

import torch
from torch import Tensor

from latcoop.core.errors import ConfigError, DataError
from latcoop.core.records import AttentionFn


def frame_attention(attention_fn: AttentionFn, ego: Tensor, history: Tensor) -> Tensor:
    """W(t) = attention_fn(F_i(t0), F_j(t)) for every received frame, in one call: [E, k, 1, h, w]."""
    E, k, C, h, w = history.shape
    ego_k = ego.unsqueeze(1).expand(E, k, C, h, w).reshape(E * k, C, h, w)
    return attention_fn(ego_k, history.reshape(E * k, C, h, w)).reshape(E, k, 1, h, w)


def check_feature_inputs(name: str, history: Tensor, tau: Tensor, ego: Tensor, channels: int, k: int, real: bool = False) -> None:
    """Raise DataError unless history [E,k,C,h,w], tau [E] integer >= 0 (``real``: or real-valued,
    finite) and ego [E,C,h,w] agree."""
    if history.dim() != 5:
        raise DataError(
            f"compensator '{name}': history must be [E, k, C, h, w] (links, history frames, channels, "
            f"rows, columns), got shape {tuple(history.shape)}. Flatten the present links before calling it."
        )
    E, hk, C, h, w = history.shape
    if hk != k or C != channels:
        raise DataError(
            f"compensator '{name}': history has k={hk} frames of C={C} channels (shape {tuple(history.shape)}) "
            f"but the compensator was built for history={k} and channels={channels}. Set "
            "compensator.history to ${data.history} and compensator.channels to ${encoder.channels}."
        )
    if tuple(ego.shape) != (E, C, h, w):
        raise DataError(
            f"compensator '{name}': ego must be the ego's current feature replicated per link, shape "
            f"{(E, C, h, w)} to match history {tuple(history.shape)}, got {tuple(ego.shape)}."
        )
    if tuple(tau.shape) != (E,):
        raise DataError(
            f"compensator '{name}': tau must hold one latency per link, shape {(E,)} to match history "
            f"{tuple(history.shape)}, got {tuple(tau.shape)}."
        )
    check_latency(name, tau, real)


def check_latency(name: str, tau: Tensor, real: bool) -> None:
    """tau [E]: whole frames (integer dtype), or for a compensator reading real ages (``real``)
    finite real-valued frames; never negative."""
    if tau.dtype == torch.bool or (tau.dtype.is_floating_point and not real):
        raise DataError(
            f"compensator '{name}': tau must be an integer tensor of frames (torch.long), got dtype "
            f"{tau.dtype}. Round latencies to whole frames before compensation."
        )
    if tau.dtype.is_floating_point and not bool(torch.isfinite(tau).all()):
        raise DataError(f"compensator '{name}': latencies must be finite frames, got {tau.tolist()}.")
    if tau.numel() and float(tau.min()) < 0:
        raise DataError(
            f"compensator '{name}': latencies must be >= 0 frames, got a minimum of {float(tau.min()):g}."
        )


def check_estimator_sizes(channels: int, history: int, width: int, levels: int, max_tau: int, max_flow: float) -> None:
    """Raise ConfigError (one line, naming the key) unless the sizes of a U-Net estimator are valid."""
    for key, value in (("channels", channels), ("history", history), ("width", width), ("max_tau", max_tau)):
        if value < 1:
            raise ConfigError(f"compensator.{key}={value}: it must be a positive integer.")
    if levels < 0:
        raise ConfigError(f"compensator.levels={levels}: use 0 (full resolution only) or more.")
    if not max_flow > 0:
        raise ConfigError(f"compensator.max_flow={max_flow}: it must be positive (cells per frame).")
