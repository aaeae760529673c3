"""What a run checks and adjusts before it starts: every task, that the root switches and the
latency block mean what they say; ``latcoop fit``, that the parts it freezes are loaded from a
trained detector, that no compensator is bypassed, and that a learnable compensator trains under
a latency."""

from __future__ import annotations

import logging
import math
from typing import Any, Optional

from omegaconf import DictConfig, OmegaConf, open_dict

from latcoop.core.errors import ConfigError

log = logging.getLogger("latcoop")


def check_frozen_parts_load(model: Any, init_from: Optional[str]) -> None:
    """A fit that freezes parts (``model.freeze``, e.g. ``model=two_stage``) must load them from
    ``model.init_from``: frozen at their random initial weights, they would train a compensator
    on a detector that detects nothing, silently. ``model``: the built CollaborativeDetector."""
    unloaded = [  # frozen parts with a parameter init_from did not load (all of them without it)
        part for part in model.frozen
        if any(f"{part}.{name}" not in model.initialised for name, _ in getattr(model, part).named_parameters())
    ]
    if not unloaded:
        return
    frozen = f"model.freeze=[{', '.join(model.frozen)}]"
    if not init_from:
        raise ConfigError(
            f"{frozen} freezes parts that nothing loads: model.init_from is not set, "
            "so they would stay at their random initial weights. Pass the trained detector, e.g. "
            "model.init_from=runs/fit/<date>/checkpoints/last.ckpt (from `latcoop fit method=disconet`), "
            "or model.freeze=[] to train every part from scratch."
        )
    raise ConfigError(
        f"{frozen} freezes {', '.join(unloaded)}, which model.init_from={init_from} does not hold (a detector "
        "with another component or shape there), so it would stay at its random initial weights. Pass a "
        f"checkpoint of the same {', '.join(unloaded)}, or leave {', '.join(unloaded)} out of model.freeze."
    )


# The root config's switches: OmegaConf keeps `untrained=no` as the string "no", which Python reads as true.
ROOT_SWITCHES = ("untrained", "test_after_fit", "deterministic", "verbose")


def check_root_keys(cfg: DictConfig) -> None:
    """The root switches are true or false, and the latency block is a positive frame period and a
    largest latency of at least 0 frames: anything else would run with a silently different meaning."""
    for key in ROOT_SWITCHES:
        value = cfg.get(key, False)
        if not isinstance(value, bool):
            raise ConfigError(f"{key}={value!r}: use {key}=true or {key}=false.")
    latency = cfg.get("latency") or {}
    max_tau, frame_s = latency.get("max_tau", 0), latency.get("frame_s", 1.0)
    if isinstance(max_tau, bool) or not isinstance(max_tau, int) or max_tau < 0:
        raise ConfigError(f"latency.max_tau={max_tau!r}: the largest latency is a whole number of frames >= 0, e.g. latency.max_tau=10.")
    if isinstance(frame_s, bool) or not isinstance(frame_s, (int, float)) or not 0 < frame_s < float("inf"):
        raise ConfigError(f"latency.frame_s={frame_s!r}: the frame period is a positive number of seconds, e.g. latency.frame_s=0.2.")


def check_learning_rate(cfg: DictConfig) -> None:
    """model.lr is a positive finite number and model.weight_decay a finite one >= 0 (nan trains
    nothing and writes a normal-looking run; a negative lr climbs the loss)."""
    model = cfg.get("model") or {}
    for key, low, strict in (("lr", 0.0, True), ("weight_decay", 0.0, False)):
        value = model.get(key, 1.0)
        number = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
        if not number or value < low or (strict and value == low):
            wanted = "a positive number, e.g. model.lr=0.001" if strict else "a number >= 0, e.g. model.weight_decay=0"
            raise ConfigError(f"model.{key}={value!r}: it must be {wanted}.")


def check_no_bypass(cfg: DictConfig) -> None:
    """``model.bypass_compensator`` is an evaluation switch: a fit with it would train the detector
    without the compensator it saves."""
    if (cfg.get("model") or {}).get("bypass_compensator"):
        raise ConfigError(
            "model.bypass_compensator=true is for evaluating a checkpoint (latcoop test / validate / predict "
            "ckpt_path=...): fit would train without the compensator it saves. Drop it, or use compensator=none "
            "to train without one."
        )


def with_learnable_latency(cfg: DictConfig, overrides: list[str]) -> DictConfig:
    """A learnable compensator trained without latency returns its input and learns nothing.

    When the command line does not choose a channel, such a run trains under the paper's random
    latency (``channel=exponential``) instead of ``ideal``; when it chose ``ideal``, say so in one line.
    """
    from importlib import resources

    from latcoop.core.registry import REGISTRY

    curriculum = "latency_curriculum" in (cfg.get("callbacks") or {})
    if curriculum or cfg.channel.get("name") != "ideal":
        return cfg
    fuser, compensator = REGISTRY.get("fuser", cfg.fuser.name), REGISTRY.get("compensator", cfg.compensator.name)
    # early and late fusion carry no features; a detection compensator (Kalman) has no passthrough
    if fuser.stage != "feature" or compensator.level != "feature" or compensator.passthrough:
        return cfg
    named = any(o.lstrip("+~").split("=", 1)[0] in ("channel", "experiment") for o in overrides)
    if named:
        log.warning(
            "compensator=%s trains under channel=ideal (tau = 0 on every link): it returns the received "
            "feature unchanged and learns nothing. Use channel=exponential or callbacks=curriculum.",
            cfg.compensator.name,
        )
        return cfg
    exponential = OmegaConf.load(str(resources.files("latcoop.conf") / "channel" / "exponential.yaml"))
    cfg = cfg.copy()
    with open_dict(cfg):
        cfg.channel = exponential  # its max_tau interpolates this run's latency block
    log.info(
        "note: compensator=%s learns nothing at tau = 0, so it trains under channel=exponential (mean %s "
        "frames, clipped to %s); name channel=... to choose another.",
        cfg.compensator.name, cfg.channel.mean, cfg.channel.max_tau,
    )
    return cfg
