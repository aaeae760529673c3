"""Progress display: a rich bar in a terminal, one plain log line per epoch elsewhere (CI, files)."""

from __future__ import annotations

import logging
import sys
import time

import lightning as L
from lightning.pytorch.callbacks import Callback, RichProgressBar

from latcoop.core.console import console_handler, format_metric

log = logging.getLogger("latcoop")


def ensure_handler(logger: logging.Logger) -> bool:
    """Give ``logger`` a stderr handler at INFO if nothing would print its records; True if added.

    A process started by ``ddp_spawn`` (e.g. ``trainer=ddp_cpu``) does not inherit the logging that
    Hydra set up in the launching process, so without this its progress lines are silently dropped
    (they reach the console, not the run folder's cli.log)."""
    if logger.hasHandlers():
        return False
    logger.addHandler(console_handler())
    logger.setLevel(logging.INFO)
    return True


class EpochLog(Callback):
    """Logs the epoch's metrics as one line, for runs without a terminal."""

    def __init__(self) -> None:
        self._start = time.perf_counter()

    def setup(self, trainer: L.Trainer, module: L.LightningModule, stage: str) -> None:
        if trainer.is_global_zero:  # one process prints, as in a single-process run
            ensure_handler(log)

    def on_train_epoch_start(self, trainer: L.Trainer, module: L.LightningModule) -> None:
        self._start = time.perf_counter()

    def on_train_batch_end(self, trainer: L.Trainer, module: L.LightningModule, outputs, batch, batch_idx: int) -> None:
        # Ten lines per epoch: enough to see progress and speed in a log file.
        total = trainer.num_training_batches
        if not isinstance(total, int) or total < 10 or (batch_idx + 1) % (total // 10):
            return
        elapsed = time.perf_counter() - self._start
        loss = trainer.callback_metrics.get("train/loss")
        log.info(
            "epoch %d: %d/%d batches (%.2f batches/s)%s",
            trainer.current_epoch + 1, batch_idx + 1, total, (batch_idx + 1) / max(elapsed, 1e-9),
            f"  train/loss={float(loss):.4f}" if loss is not None else "",
        )

    def on_train_epoch_end(self, trainer: L.Trainer, module: L.LightningModule) -> None:
        self._emit(trainer, f"epoch {trainer.current_epoch + 1}/{trainer.max_epochs}", "train/")

    def on_validation_end(self, trainer: L.Trainer, module: L.LightningModule) -> None:
        # after the module's epoch-end hook, so the epoch's AP is in callback_metrics
        if not trainer.sanity_checking and trainer.state.fn == "fit":
            self._emit(trainer, f"epoch {trainer.current_epoch + 1} validation", "val/")

    def _emit(self, trainer: L.Trainer, what: str, prefix: str) -> None:
        shown = {k: float(v) for k, v in trainer.callback_metrics.items() if k.startswith(prefix) and v.numel() == 1}
        metrics = "  ".join(f"{k}={format_metric(k, v).replace(' ', '')}" for k, v in sorted(shown.items()))
        log.info("%s (%.1f s)  %s", what, time.perf_counter() - self._start, metrics)


class EpochBar(RichProgressBar):
    """Lightning's rich bar, counting epochs from 1 of max_epochs as latcoop's log lines do
    ("Epoch 1/2", not Lightning's "Epoch 0/1")."""

    def _get_train_description(self, current_epoch: int) -> str:
        description = f"Epoch {current_epoch + 1}"
        if self.trainer.max_epochs is not None and self.trainer.max_epochs > 0:
            description += f"/{self.trainer.max_epochs}"
        return f"{description:{len(self.validation_description)}}"


def progress_callbacks() -> tuple[list[Callback], bool]:
    """Callbacks for the progress display, and whether Lightning's own bar stays enabled."""
    if sys.stdout.isatty():
        return [EpochBar(leave=True)], True
    return [EpochLog()], False
