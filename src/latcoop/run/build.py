"""Assembly: turn a composed config into components, the detector, the data module and the trainer."""

from __future__ import annotations

import inspect
import logging
from typing import Any

import lightning as L
import torch
from hydra.utils import instantiate
from lightning.fabric.utilities.exceptions import MisconfigurationException
from lightning.pytorch.callbacks import LearningRateMonitor
from omegaconf import DictConfig, OmegaConf, open_dict
from torch import nn

from latcoop.core import registry
from latcoop.core.errors import ConfigError
from latcoop.latency.message_size import message_bytes
from latcoop.model.checkpoints import load_checkpoint, stored_config
from latcoop.model.detector import CollaborativeDetector
from latcoop.run.callbacks.message_bytes import MessageBytes
from latcoop.run.callbacks.progress import progress_callbacks
from latcoop.run.callbacks.throughput import Throughput

COMPONENT_GROUPS = ("encoder", "compensator", "fuser", "head")
log = logging.getLogger("latcoop")


def plain(cfg: Any) -> Any:
    """A resolved plain-Python copy of a config node (dicts/lists), for constructors."""
    return OmegaConf.to_container(cfg, resolve=True) if OmegaConf.is_config(cfg) else cfg


def build_model(cfg: DictConfig, warm_start: bool = True) -> CollaborativeDetector:
    """The four components from their groups, wired into a CollaborativeDetector, which loads
    ``model.init_from`` and ``model.teacher`` through the loaders below.

    ``warm_start=False`` skips ``model.init_from``: for a model whose every tensor comes from its own
    checkpoint next, so that evaluating a two-stage run does not need the stage-1 file it started from.
    """
    parts = {group: registry.build(group, plain(cfg[group])) for group in COMPONENT_GROUPS}
    model_args = plain(cfg.model)
    if not warm_start:
        model_args["init_from"] = None
    registry.check_arguments(CollaborativeDetector, {**parts, **model_args}, where="model", prefix="model")
    metric = plain(cfg.metric) if cfg.get("metric") is not None else None
    return CollaborativeDetector(
        **parts, **model_args, metric=metric, config=stored_part(cfg),
        init_loader=init_from_checkpoint, teacher_loader=teacher_from_checkpoint,
    )


def init_from_checkpoint(model: nn.Module, path: str) -> set[str]:
    """``model.init_from``: load the checkpoint's tensors that ``model`` has with the same shape
    (non-strict), say what was loaded and what starts fresh, and return the loaded names."""
    state = load_checkpoint(path, key="model.init_from")["state_dict"]
    own = model.state_dict()
    usable = {k: v for k, v in state.items() if k in own and own[k].shape == v.shape}
    model.load_state_dict(usable, strict=False)
    # the parts the checkpoint does not have (a new compensator) start fresh; a shape mismatch
    # in a part it does have means another architecture, which must not pass silently
    mismatched = sorted(k for k, v in state.items() if k in own and own[k].shape != v.shape)
    fresh = sorted({k.split(".", 1)[0] for k in own if k not in usable})
    message = f"model.init_from={path}: loaded {len(usable)} of {len(own)} tensors; fresh: {', '.join(fresh) or 'none'}"
    if mismatched:
        log.warning("%s; %d tensors of another shape were skipped (another architecture?), e.g. %s",
                    message, len(mismatched), ", ".join(mismatched[:3]))
    else:
        log.info(message)
    return set(usable)


def model_from_checkpoint(path: str, checkpoint: dict | None = None) -> CollaborativeDetector:
    """A detector rebuilt from the config inside a checkpoint, with its trained weights (also the
    loader of ``model.teacher``); ``checkpoint``: the file's contents when already loaded."""
    checkpoint = load_checkpoint(path) if checkpoint is None else checkpoint
    cfg = OmegaConf.create(stored_config(checkpoint, path))
    with open_dict(cfg):
        cfg.model.teacher = None  # a teacher's own teacher is never needed
    model = build_model(cfg, warm_start=False)
    model.load_state_dict(checkpoint["state_dict"])
    return model


def teacher_from_checkpoint(path: str) -> CollaborativeDetector:
    """``model.teacher``: the distillation teacher, rebuilt from its checkpoint."""
    return model_from_checkpoint(path, load_checkpoint(path, key="model.teacher"))


def checkpoint_validation(path: str, channel: dict, model_keys: dict | None = None) -> tuple[CollaborativeDetector, Any]:
    """A trained detector (eval mode) and the validation loader of its own run config under ``channel``
    (batches of 8), for the probes of the research area. ``model_keys`` change the data module's config
    only (e.g. ``{"flow_weight": 1.0}`` so that the batches carry the world's motion)."""
    checkpoint = load_checkpoint(path)  # read once: the model and the data module's config come from it
    model = model_from_checkpoint(path, checkpoint).eval()
    cfg = OmegaConf.create(stored_config(checkpoint, path))
    cfg.channel = OmegaConf.create(channel)
    cfg.data.batch_size = 8
    for key, value in (model_keys or {}).items():
        cfg.model[key] = value
    datamodule = build_datamodule(cfg)
    datamodule.setup("validate")
    return model, datamodule.val_dataloader()


def stored_part(cfg: DictConfig) -> dict:
    """What a checkpoint keeps of the run config (everything but the run-folder-bound groups)."""
    keep = {k: cfg[k] for k in cfg if k not in ("callbacks", "logger", "hydra")}
    return plain(OmegaConf.create(keep)) if keep else {}


def _takes(group: str, name: Any, argument: str) -> bool:
    """Whether the registered ``group``/``name`` component's constructor takes ``argument`` (what
    the builders inject: the message size, the pose-error model, the world's motion)."""
    factory = registry.get(group, name) if name is not None else None
    return factory is not None and argument in inspect.signature(factory).parameters


def build_channel(cfg: DictConfig) -> Any:
    """The latency channel of ``cfg.channel``. A channel whose constructor takes ``message_bytes``
    (``bandwidth``) gets the bytes per message of the configured model (``latcoop.latency.message_size``),
    so the message size is stated once, by the encoder and fuser, never in the channel's YAML."""
    args = plain(cfg.channel)
    extra: dict[str, Any] = {}
    if _takes("channel", args.get("name"), "message_bytes") and "message_bytes" not in args:
        size = message_bytes(cfg)
        if size is None:
            raise ConfigError(
                f"channel={args['name']} needs the bytes per message, but encoder={cfg.encoder.get('name')} / "
                f"fuser={cfg.fuser.get('name')} do not state them (data.grid range/cell/z_cells and encoder.channels "
                "and encoder.stride, or head.max_detections for late fusion). Add those keys or choose another channel."
            )
        extra["message_bytes"] = size
    return registry.build("channel", args, **extra)


def build_datamodule(cfg: DictConfig) -> L.LightningDataModule:
    """The data module of ``cfg.data`` fed by the latency channel of ``cfg.channel`` (``build_channel``)
    and the pose-error model of ``cfg.pose_error`` (absent or ``none``: exact poses)."""
    channel = build_channel(cfg)
    extra: dict[str, Any] = {"channel": channel}
    pose_cfg = plain(cfg.get("pose_error")) or {"name": "none"}
    pose_error = registry.build("pose_error", pose_cfg)
    data_name = cfg.data.get("name")
    if _takes("data", data_name, "pose_error"):
        extra["pose_error"] = pose_error
    elif pose_cfg["name"] != "none":  # data without reported poses (random, a plugin) cannot honour it
        raise ConfigError(
            f"data={data_name} does not model pose error, so pose_error={pose_cfg['name']} would be ignored. "
            "Use pose_error=none with it, or data=default|tiny|v2xsim."
        )
    # the world's motion per cell costs ~5 ms a sample: only the losses that read it ask for it
    model = cfg.get("model") or {}
    if _takes("data", data_name, "motion_flow") and float(model.get("flow_weight") or 0) > 0:
        extra["motion_flow"] = True
    if _takes("data", data_name, "forward_motion") and float(model.get("motion_weight") or 0) > 0:
        extra["forward_motion"] = True  # the tracks' future supervises (and, at test, scores) the motion estimate
    return registry.build("data", plain(cfg.data), **extra)


def _instantiate_all(group: str, node: Any) -> list:
    """Instantiate each named entry of a callbacks/logger group; null entries are dropped."""
    objects = []
    for name, sub in (node or {}).items():
        if sub is None:
            continue
        try:
            objects.append(instantiate(sub))
        except Exception as err:
            raise ConfigError(f"{group}.{name} could not be built: {_cause(err)}. Check its keys in conf/{group}/.") from err
    return objects


def _cause(err: BaseException) -> str:
    while err.__cause__ is not None:
        err = err.__cause__
    return f"{type(err).__name__}: {err}"


def check_monitored(callbacks: list, cfg: DictConfig) -> None:
    """A callback that monitors an AP (the checkpoint's ``val/ap@0.5``) needs that IoU among
    ``metric.iou_thresholds``; otherwise Lightning fails only after the first epoch's validation."""
    thresholds = [float(x) for x in (cfg.get("metric") or {}).get("iou_thresholds") or []]
    for callback in callbacks:
        monitor = str(getattr(callback, "monitor", None) or "")
        if "/ap@" in monitor and thresholds and float(monitor.rsplit("@", 1)[1]) not in thresholds:
            raise ConfigError(
                f"The checkpoint callback monitors {monitor}, but metric.iou_thresholds={thresholds} does not compute it: "
                f"add {monitor.rsplit('@', 1)[1]} to metric.iou_thresholds, or set "
                f"callbacks.model_checkpoint.monitor=val/ap@{thresholds[0]:g}."
            )


def build_trainer(cfg: DictConfig) -> L.Trainer:
    """A Lightning Trainer with the configured callbacks and loggers plus the progress display."""
    args = plain(cfg.trainer)
    target = args.pop("_target_", "lightning.Trainer")
    if target not in ("lightning.Trainer", "lightning.pytorch.Trainer"):
        raise ConfigError(f"trainer._target_ must be lightning.Trainer, not {target}.")
    progress, bar = progress_callbacks()
    callbacks = _instantiate_all("callbacks", cfg.get("callbacks")) + progress + [Throughput()]
    size = message_bytes(cfg) if cfg.get("fuser") is not None else None
    if size is not None:  # test/bytes_per_message and test/bytes_per_ego_frame
        callbacks.append(MessageBytes(size))
    loggers = _instantiate_all("logger", cfg.get("logger"))
    if not loggers:  # nothing to report learning rates to (logger=none)
        callbacks = [c for c in callbacks if not isinstance(c, LearningRateMonitor)]
    registry.check_arguments(L.Trainer, args, where="trainer", prefix="trainer")
    if cfg.get("task") == "fit":  # an evaluation saves no checkpoint
        check_monitored(callbacks, cfg)
    if not any(hasattr(c, "monitor") for c in callbacks):
        args.setdefault("enable_checkpointing", False)
    # latcoop's start line gives the parameter count; Lightning's table comes with verbose=true
    args.setdefault("enable_model_summary", bool(cfg.get("verbose", False)))
    precision = str(args.get("precision", ""))
    if precision in ("bf16-true", "16-true"):
        raise ConfigError(
            f"trainer.precision={precision} keeps the weights in half precision, which latcoop's metrics and anchor "
            "boxes do not support. Use trainer.precision=bf16-mixed (on a CPU or GPU with bfloat16) or 16-mixed (on a "
            "GPU): the weights stay float32 and the convolutions run in half precision."
        )
    try:
        trainer = L.Trainer(**args, callbacks=callbacks, logger=loggers or False, enable_progress_bar=bar)
    except MisconfigurationException as err:  # e.g. trainer=gpu on a machine without a GPU
        raise ConfigError(
            f"The trainer cannot be built: {err} Check the trainer options (trainer=default picks the "
            "device automatically; trainer=cpu forces the CPU)."
        ) from err
    warn_emulated_bf16(trainer)
    return trainer


def warn_emulated_bf16(trainer: L.Trainer) -> bool:
    """Say so when bf16-mixed runs on a CPU without bfloat16 instructions (torch then emulates them,
    usually slower than float32); returns whether it warned."""
    if not (str(trainer.precision).startswith("bf16") and trainer.strategy.root_device.type == "cpu"):
        return False
    supported = getattr(torch.ops.mkldnn, "_is_mkldnn_bf16_supported", None)  # private: absent in some builds
    if supported is None or supported():
        return False
    log.warning("trainer.precision=%s on a CPU without bfloat16 instructions (avx512_bf16 / AMX): torch emulates "
                "them, which is usually slower than trainer.precision=32-true.", trainer.precision)
    return True
