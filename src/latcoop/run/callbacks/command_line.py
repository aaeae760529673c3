"""Keeps the `latcoop fit` command line in every checkpoint, so that evaluating one recomposes it
(latcoop.run.checkpoint_config); the resolved run config is saved beside it by the detector."""

from __future__ import annotations

from typing import Any

import lightning as L
from lightning.pytorch.callbacks import Callback

from latcoop.model.checkpoints import OVERRIDES_KEY


class StoreOverrides(Callback):
    """Writes ``overrides`` (Hydra's task overrides of this run) into each checkpoint it saves."""

    def __init__(self, overrides: list[str]) -> None:
        self.overrides = [str(o) for o in overrides]

    def on_save_checkpoint(self, trainer: L.Trainer, pl_module: L.LightningModule, checkpoint: dict[str, Any]) -> None:
        checkpoint[OVERRIDES_KEY] = list(self.overrides)  # plain strings: loadable with weights_only
