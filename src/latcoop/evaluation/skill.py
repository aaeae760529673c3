"""Feature-space skill of a latency compensator, as a DDP-safe ``torchmetrics.Metric``.

For every link, the estimate and the stale message (the newest received feature, warped to the
ego's now) are compared with the target (the neighbour's true current feature):

    skill = 1 - sum (estimate - target)^2 / sum (stale - target)^2

on all cells, on the cells of cars that moved between t - tau and t (``latcoop.data.motion``) and on
the other, static cells; squared errors are summed over links first, per latency. 0 means "no
better than passing the stale message on" (``none``), 1 a perfect estimate, < 0 worse than stale.
A compensator that works has skill > 0 on moving cells and about 0 on static ones. The mean
confidence M of time modulation is tracked beside it, on the same three regions: a time modulation
that knows where the world moved trusts the estimate more on moving cells than on static ones.
"""

from __future__ import annotations

from typing import Optional

import torch
from torch import Tensor
from torchmetrics import Metric

REGIONS = ("all", "moving", "static")
CONFIDENCE_KEYS = ("confidence", "confidence_moving", "confidence_static")  # M's mean on each region
TAU_CAP = 32  # latencies above are counted with tau = TAU_CAP


def region_sums(value: Tensor, moving: Optional[Tensor]) -> Tensor:
    """Per-link sums [E, 3] of a one-channel map ``value`` [E, 1, h, w] on all, moving and static
    cells (``moving`` None: the moving and static columns are NaN)."""
    total = value.flatten(1).sum(1)
    if moving is None:
        nan = torch.full_like(total, float("nan"))
        return torch.stack([total, nan, nan], dim=1)
    on_moving = (value * moving).flatten(1).sum(1)
    return torch.stack([total, on_moving, total - on_moving], dim=1)


def squared_errors(value: Tensor, target: Tensor, moving: Optional[Tensor]) -> Tensor:
    """Per-link sums of squared errors [E, 3] on all, moving and static cells.

    ``value``, ``target`` [E, C, h, w]; ``moving`` [E, 1, h, w] in [0, 1] (None: nothing known to move,
    then the moving and static columns are NaN)."""
    return region_sums((value - target).square().sum(dim=1, keepdim=True), moving)


def _ratio(numerator: Tensor, denominator: Tensor) -> Tensor:
    """numerator / denominator where the denominator is positive, NaN elsewhere."""
    nan = torch.full_like(numerator, float("nan"))
    return torch.where(denominator > 0, numerator / denominator.clamp_min(1e-30), nan)


class FeatureSkill(Metric):
    """Accumulates estimate and stale errors per latency; ``compute`` gives skills and confidence."""

    full_state_update = False

    def __init__(self) -> None:
        super().__init__()
        bins = TAU_CAP + 1
        self.add_state("estimate_err", torch.zeros(bins, 3, dtype=torch.float64), dist_reduce_fx="sum")
        self.add_state("stale_err", torch.zeros(bins, 3, dtype=torch.float64), dist_reduce_fx="sum")
        self.add_state("confidence_sum", torch.zeros(bins, 3, dtype=torch.float64), dist_reduce_fx="sum")
        self.add_state("confidence_cells", torch.zeros(bins, 3, dtype=torch.float64), dist_reduce_fx="sum")
        self.add_state("links", torch.zeros(bins, dtype=torch.float64), dist_reduce_fx="sum")

    def update(
        self,
        tau: Tensor,
        estimate_err: Tensor,
        stale_err: Tensor,
        confidence: Optional[Tensor] = None,
        moving: Optional[Tensor] = None,
    ) -> None:
        """tau [E]; estimate_err, stale_err [E, 3] (``squared_errors``); confidence [E, 1, h, w] the
        map M of time modulation, split by ``moving`` [E, 1, h, w] as the errors are."""
        index = tau.long().clamp(0, TAU_CAP)
        self.estimate_err.index_add_(0, index, estimate_err.double().nan_to_num(0.0))
        self.stale_err.index_add_(0, index, stale_err.double().nan_to_num(0.0))
        self.links.index_add_(0, index, torch.ones_like(index, dtype=torch.float64))
        if confidence is not None:
            confidence = confidence.detach().double()
            self.confidence_sum.index_add_(0, index, region_sums(confidence, moving).nan_to_num(0.0))
            cells = region_sums(torch.ones_like(confidence), moving).nan_to_num(0.0)
            self.confidence_cells.index_add_(0, index, cells)

    def compute(self) -> dict[str, Tensor]:
        """``skill_<region>`` over every latency > 0, ``skill_<region>@tau<t>`` per latency seen;
        where time modulation reported M, its mean ``confidence`` on all cells, ``confidence_moving``,
        ``confidence_static`` (NaN where no cell is in the region), each also ``@tau<t>``."""
        out: dict[str, Tensor] = {}
        late = slice(1, None)  # tau = 0 returns the message unchanged by contract
        overall = 1.0 - _ratio(self.estimate_err[late].sum(0), self.stale_err[late].sum(0))
        for r, region in enumerate(REGIONS):
            out[f"skill_{region}"] = overall[r].float()
        per_tau = 1.0 - _ratio(self.estimate_err, self.stale_err)
        for t in torch.nonzero(self.links[late] > 0).flatten().tolist():
            for r, region in enumerate(REGIONS):
                out[f"skill_{region}@tau{t + 1}"] = per_tau[t + 1, r].float()
        if self.confidence_cells[late, 0].sum() > 0:
            overall = _ratio(self.confidence_sum[late].sum(0), self.confidence_cells[late].sum(0))
            per_tau = _ratio(self.confidence_sum, self.confidence_cells)
            for r, name in enumerate(CONFIDENCE_KEYS):
                out[name] = overall[r].float()
                for t in torch.nonzero(self.confidence_cells[late, 0] > 0).flatten().tolist():
                    out[f"{name}@tau{t + 1}"] = per_tau[t + 1, r].float()
        return out
