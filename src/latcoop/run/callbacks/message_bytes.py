"""Logs the message size of a test run: ``test/bytes_per_message`` and ``test/bytes_per_ego_frame``."""

from __future__ import annotations

from typing import Any

import lightning as L
from lightning.pytorch.callbacks import Callback


class MessageBytes(Callback):
    """``test/bytes_per_message``: bytes of one message on one link (``latcoop.latency.message_size``);
    ``test/bytes_per_ego_frame``: bytes an ego receives per frame, the delivered messages of its
    links times that size, averaged over the test samples (dropped messages carry nothing)."""

    def __init__(self, bytes_per_message: int) -> None:
        self.bytes_per_message = int(bytes_per_message)

    def on_test_batch_end(
        self, trainer: L.Trainer, module: L.LightningModule, outputs: Any, batch: Any, batch_idx: int, dataloader_idx: int = 0
    ) -> None:
        mask = getattr(batch, "neighbour_mask", None)
        if mask is None:
            return
        size = float(self.bytes_per_message)
        received = mask.sum(dim=1).double().mean() * size  # float64: exact for any realistic byte count
        # epoch means weighted by batch size, synchronised across DDP ranks as the detector's metrics
        module.log("test/bytes_per_message", size, batch_size=mask.shape[0], sync_dist=True)
        module.log("test/bytes_per_ego_frame", received, batch_size=mask.shape[0], sync_dist=True)
