"""The detector's optimiser: Adam, the parts loaded by init_from at their own lr, optional steps."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any, Optional

import torch
from torch import nn

from latcoop.core.errors import ConfigError, is_number


class OptimiserSettings:
    """``model.lr``, ``weight_decay``, ``lr_milestones``, ``lr_gamma`` and ``init_lr_scale``."""

    def __init__(self, lr: float, weight_decay: float, milestones: Optional[list], gamma: float, init_lr_scale: float) -> None:
        if not (is_number(init_lr_scale) and init_lr_scale > 0):
            raise ConfigError(f"model.init_lr_scale={init_lr_scale!r}: it must be a positive number (1 = the same lr as fresh parts).")
        self.lr, self.weight_decay, self.gamma, self.init_lr_scale = lr, weight_decay, gamma, float(init_lr_scale)
        self.milestones = list(milestones or [])

    def configure(self, named_parameters: Iterable[tuple[str, nn.Parameter]], initialised: set[str]) -> Any:
        """What ``LightningModule.configure_optimizers`` returns, over the trainable parameters."""
        named = [(n, p) for n, p in named_parameters if p.requires_grad]
        if not named:
            raise ConfigError("Every parameter is frozen (model.freeze); nothing to train.")
        lr, scale = self.lr, self.init_lr_scale
        # Parts loaded by init_from (a trained detector fine-tuned beside a fresh compensator) may
        # train slower than the fresh ones, so the compensator can learn fast without undoing them.
        groups = [
            {"params": [p for n, p in named if (n in initialised) == loaded], "lr": lr * (scale if loaded else 1.0)}
            for loaded in (False, True)
        ]
        groups = [g for g in groups if g["params"]]
        optimiser = torch.optim.Adam(groups, lr=lr, weight_decay=self.weight_decay)
        if not self.milestones:
            return optimiser
        scheduler = torch.optim.lr_scheduler.MultiStepLR(optimiser, self.milestones, self.gamma)
        return {"optimizer": optimiser, "lr_scheduler": scheduler}
