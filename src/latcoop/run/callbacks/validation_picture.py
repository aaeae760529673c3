"""A picture of one fixed validation sample at every validation epoch, in TensorBoard (``val/picture``):
the ego's and the neighbours' grids, ground truth and detections coloured by their AP outcome.
Chosen with ``callbacks=pictures``; without TensorBoard the pictures are PNGs in ``folder``."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import lightning as L
import torch

from latcoop.core.errors import ConfigError
from latcoop.core.files import save_figure


class ValidationPicture(L.Callback):
    """Draw validation sample ``sample`` after every ``every_n_epochs`` validation epochs."""

    def __init__(
        self, folder: Optional[str] = None, sample: int = 0, every_n_epochs: int = 1, iou: float = 0.5, score_min: float = 0.3
    ) -> None:
        if sample < 0 or every_n_epochs < 1:
            raise ConfigError(f"callbacks.validation_picture: sample={sample} must be >= 0 and every_n_epochs={every_n_epochs} >= 1.")
        self.folder = Path(folder) if folder else None  # the PNGs, when no logger takes figures (None: the run folder's pictures/)
        self.sample, self.every, self.iou, self.score_min = int(sample), int(every_n_epochs), float(iou), float(score_min)

    def on_validation_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        if trainer.sanity_checking or not trainer.is_global_zero or trainer.current_epoch % self.every:
            return
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from latcoop.reporting.pictures.bev import Panel, draw_panel, legend, sample_grids

        dataset = trainer.datamodule.datasets["val"]
        if self.sample >= len(dataset):
            raise ConfigError(f"callbacks.validation_picture.sample={self.sample}: the validation split has {len(dataset)} samples.")
        sample = dataset[self.sample]
        batch = trainer.datamodule.collate_fn([sample]).to(pl_module.device)
        with torch.no_grad():
            det = pl_module.detect(batch)
        keep, real = det.mask[0].bool(), batch.gt_mask[0].bool()
        range_m = trainer.datamodule.range_m
        ego, neighbours = sample_grids(sample, range_m)
        panel = Panel(f"validation sample {self.sample}, epoch {trainer.current_epoch + 1}, tau per link {batch.tau[0].tolist()}",
                      ego, neighbours, det.boxes[0][keep].cpu(), det.scores[0][keep].cpu(), batch.gt_boxes[0][real].cpu())
        fig, ax = plt.subplots(figsize=(6.0, 6.6))
        draw_panel(ax, panel, range_m, self.iou, self.score_min)
        legend(fig)
        fig.tight_layout(rect=(0, 0.08, 1, 1))
        boards = [lg.experiment for lg in trainer.loggers if hasattr(getattr(lg, "experiment", None), "add_figure")]
        for board in boards:  # TensorBoard
            board.add_figure("val/picture", fig, global_step=trainer.global_step, close=False)
        if boards:
            plt.close(fig)
        else:
            save_figure(fig, (self.folder or run_folder(trainer) / "pictures") / f"val_epoch{trainer.current_epoch + 1:03d}.png", rect=(0, 0.08, 1, 1), dpi=90)


def run_folder(trainer: L.Trainer) -> Path:
    """The run's folder: Hydra's output folder under `latcoop`, else the trainer's root (never the
    working folder by accident: a Trainer built by hand writes where it was told)."""
    from hydra.core.hydra_config import HydraConfig

    return Path(HydraConfig.get().runtime.output_dir) if HydraConfig.initialized() else Path(trainer.default_root_dir)
