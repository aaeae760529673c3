"""Assembly: turn a composed config into components, the detector, the data module and the trainer."""

from __future__ import annotations

from collections.abc import Iterator
from itertools import islice
from typing import Any, Optional

import lightning as L
from hydra.utils import instantiate
from lightning.fabric.utilities.exceptions import MisconfigurationException
from lightning.pytorch.callbacks import LearningRateMonitor
from omegaconf import DictConfig, OmegaConf, open_dict
from torch.utils.data import DataLoader

from latcoop import registry
from latcoop.callbacks.progress import progress_callbacks
from latcoop.callbacks.throughput import Throughput
from latcoop.detector import CollaborativeDetector
from latcoop.errors import ConfigError

COMPONENT_GROUPS = ("encoder", "compensator", "fuser", "head")


def plain(cfg: Any) -> Any:
    """A resolved plain-Python copy of a config node (dicts/lists), for constructors."""
    return OmegaConf.to_container(cfg, resolve=True) if OmegaConf.is_config(cfg) else cfg


def build_model(cfg: DictConfig) -> CollaborativeDetector:
    """The four components from their groups, wired into a CollaborativeDetector."""
    parts = {group: registry.build(group, plain(cfg[group])) for group in COMPONENT_GROUPS}
    model_args = plain(cfg.model)
    registry.check_arguments(CollaborativeDetector, {**parts, **model_args}, where="model", prefix="model")
    return CollaborativeDetector(**parts, **model_args, config=stored_part(cfg))


def model_from_checkpoint(path: str) -> CollaborativeDetector:
    """A detector rebuilt from the config inside a checkpoint, with its trained weights."""
    from latcoop.checkpoints import load_checkpoint, stored_config

    checkpoint = load_checkpoint(path)
    cfg = OmegaConf.create(stored_config(checkpoint, path))
    with open_dict(cfg):
        cfg.model.teacher = None  # a teacher's own teacher is never needed
    model = build_model(cfg)
    model.load_state_dict(checkpoint["state_dict"])
    return model


def stored_part(cfg: DictConfig) -> dict:
    """What a checkpoint keeps of the run config (everything but the run-folder-bound groups)."""
    keep = {k: cfg[k] for k in cfg if k not in ("callbacks", "logger", "hydra")}
    return plain(OmegaConf.create(keep)) if keep else {}


def build_datamodule(cfg: DictConfig) -> L.LightningDataModule:
    """The data module of ``cfg.data`` fed by the latency channel of ``cfg.channel``."""
    channel = registry.build("channel", plain(cfg.channel))
    return registry.build("dataset", plain(cfg.data), channel=channel)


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


def build_trainer(cfg: DictConfig) -> L.Trainer:
    """A Lightning Trainer with the configured callbacks and loggers plus the progress display."""
    args = plain(cfg.trainer)
    target = args.pop("_target_", "lightning.Trainer")
    if target not in ("lightning.Trainer", "lightning.pytorch.Trainer"):
        raise ConfigError(f"trainer._target_ must be lightning.Trainer, not {target}.")
    progress, bar = progress_callbacks()
    callbacks = _instantiate_all("callbacks", cfg.get("callbacks")) + progress + [Throughput()]
    loggers = _instantiate_all("logger", cfg.get("logger"))
    if not loggers:  # nothing to report learning rates to (logger=none)
        callbacks = [c for c in callbacks if not isinstance(c, LearningRateMonitor)]
    registry.check_arguments(L.Trainer, args, where="trainer", prefix="trainer")
    if not any(hasattr(c, "monitor") for c in callbacks):
        args.setdefault("enable_checkpointing", False)
    try:
        return L.Trainer(**args, callbacks=callbacks, logger=loggers or False, enable_progress_bar=bar)
    except MisconfigurationException as err:  # e.g. trainer=gpu on a machine without a GPU
        raise ConfigError(
            f"The trainer cannot be built: {err} Check the trainer options (trainer=default picks the "
            "device automatically; trainer=cpu forces the CPU)."
        ) from err


class ResumableDataLoader(DataLoader):
    """A DataLoader whose position inside an epoch travels in checkpoints.

    Lightning saves ``state_dict()`` of every train loader that has one and calls ``load_state_dict``
    on resume; the first epoch after a mid-epoch resume then skips the batches the killed run already
    trained on, by index only (no sample is loaded), so the data order matches an uninterrupted run.
    Works with DDP: Lightning rebuilds this class around its distributed sampler, and each rank skips
    its own shard's batches. The skip applies only if the sampler resumes in the saved epoch.
    """

    _yielded = 0  # batches handed out by the current iterator (batch index + 1 at a save)
    _resume: Optional[dict] = None
    _skip = 0

    def state_dict(self) -> dict[str, Any]:
        return {"epoch": _sampler_epoch(self), "batches": int(self._yielded)}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self._resume = dict(state)

    @property
    def _index_sampler(self) -> Any:
        sampler = super()._index_sampler
        return _SkipFirst(sampler, self._skip) if self._skip else sampler

    def __iter__(self) -> Iterator[Any]:
        # A generator: its body runs at the first batch, after Lightning has set the sampler's epoch.
        resume, self._resume = self._resume, None
        skip = 0
        if resume and resume.get("epoch") is not None and resume.get("epoch") == _sampler_epoch(self):
            skip = int(resume.get("batches", 0))
        self._skip = skip
        try:
            iterator = super().__iter__()  # the index sampler is read (with the skip) right here
        finally:
            self._skip = 0
        self._yielded = skip
        for batch in iterator:
            self._yielded += 1
            yield batch


class _SkipFirst:
    """The first ``count`` batches of a batch sampler left out."""

    def __init__(self, sampler: Any, count: int) -> None:
        self.sampler, self.count = sampler, int(count)

    def __iter__(self) -> Iterator[Any]:
        return islice(iter(self.sampler), self.count, None)

    def __len__(self) -> int:
        return max(len(self.sampler) - self.count, 0)


def _sampler_epoch(loader: DataLoader) -> Optional[int]:
    epoch = getattr(loader.sampler, "epoch", None)
    return int(epoch) if epoch is not None else None


def make_train_loader_resumable(datamodule: L.LightningDataModule) -> L.LightningDataModule:
    """Make ``datamodule.train_dataloader()`` return a ResumableDataLoader (in place; returned too).

    A loader that is already resumable (has ``state_dict``/``load_state_dict``) is left as it is.
    """
    datamodule.train_dataloader = _ResumableTrainLoader(datamodule)
    return datamodule


class _ResumableTrainLoader:
    """The data module's own train_dataloader, its loader made resumable (picklable for ddp_spawn)."""

    def __init__(self, datamodule: L.LightningDataModule) -> None:
        self.datamodule = datamodule

    def __call__(self) -> Any:
        loader = type(self.datamodule).train_dataloader(self.datamodule)
        if type(loader) is DataLoader:
            # Same object and arguments, new class: Lightning's saved init arguments (used to rebuild
            # the loader around a distributed sampler) stay valid.
            loader.__class__ = ResumableDataLoader
        return loader
