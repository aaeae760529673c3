"""Progress display: a rich bar in a terminal, one plain log line per epoch elsewhere (CI, files)."""

from __future__ import annotations

import logging
import sys
import time

import lightning as L
from lightning.pytorch.callbacks import Callback, RichProgressBar

log = logging.getLogger("latcoop")


class EpochLog(Callback):
    """Logs the epoch's metrics as one line, for runs without a terminal."""

    def __init__(self) -> None:
        self._start = time.perf_counter()

    def on_train_epoch_start(self, trainer: L.Trainer, module: L.LightningModule) -> None:
        self._start = time.perf_counter()

    def on_train_epoch_end(self, trainer: L.Trainer, module: L.LightningModule) -> None:
        self._emit(trainer, f"epoch {trainer.current_epoch + 1}/{trainer.max_epochs}", "train/")

    def on_validation_epoch_end(self, trainer: L.Trainer, module: L.LightningModule) -> None:
        if not trainer.sanity_checking and trainer.state.fn == "fit":
            self._emit(trainer, f"epoch {trainer.current_epoch + 1} validation", "val/")

    def _emit(self, trainer: L.Trainer, what: str, prefix: str) -> None:
        shown = {k: float(v) for k, v in trainer.callback_metrics.items() if k.startswith(prefix) and v.numel() == 1}
        metrics = "  ".join(f"{k}={v:.4f}" for k, v in sorted(shown.items()))
        log.info("%s (%.1f s)  %s", what, time.perf_counter() - self._start, metrics)


def progress_callbacks() -> tuple[list[Callback], bool]:
    """Callbacks for the progress display, and whether Lightning's own bar stays enabled."""
    if sys.stdout.isatty():
        return [RichProgressBar(leave=True)], True
    return [EpochLog()], False
