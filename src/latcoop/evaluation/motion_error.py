"""How well a forward-moving compensator (``bev_flow``) knows where each car goes, against the
tracks' future (``latcoop.data.motion.forward_motion``), as a DDP-safe ``torchmetrics.Metric``.

On the feature cells a car covers at t - tau (half or more of the cell), the estimated displacement
is compared with the true one: ``motion_error_m`` is the mean position error at the ego's present
(metres) of the cars moving at >= 1 m/s, ``velocity_error_mps`` the same divided by the latency in
seconds, each also ``@tau<t>`` and ``@speed<lo>-<hi>`` (m/s over the horizon); ``motion_error_m_parked``
covers the cars below 1 m/s, which a good estimate leaves where they are.
"""

from __future__ import annotations

import torch
from torch import Tensor
from torchmetrics import Metric

from latcoop.evaluation.skill import TAU_CAP
from latcoop.geometry.warp import target_flow

SPEED_BINS = (1.0, 5.0, 10.0, 15.0)  # m/s: bins 1-5, 5-10, 10-15, 15+ (below 1: parked)


class MotionError(Metric):
    """Accumulates position errors per latency and per speed bin of the moving cars' cells."""

    full_state_update = False

    def __init__(self, range_m: float, frame_s: float) -> None:
        super().__init__()
        self.range_m, self.frame_s = float(range_m), float(frame_s)
        self.add_state("by_tau", torch.zeros(TAU_CAP + 1, 2, dtype=torch.float64), dist_reduce_fx="sum")
        self.add_state("by_speed", torch.zeros(len(SPEED_BINS), 3, dtype=torch.float64), dist_reduce_fx="sum")
        self.add_state("parked", torch.zeros(2, dtype=torch.float64), dist_reduce_fx="sum")

    def update(self, displacement: Tensor, forward_motion: Tensor, tau: Tensor) -> None:
        """displacement [E, 2, h, w] (feature cells, ``Compensated.displacement``), forward_motion
        [E, 3, H, W] of the same links, tau [E] frames."""
        target, covered = target_flow(forward_motion, tuple(displacement.shape[-2:]), self.range_m)
        cell_m = 2 * self.range_m / displacement.shape[-1]
        error = (displacement.detach() - target).norm(dim=1) * cell_m  # [E, h, w] metres
        seconds = (tau.double() * self.frame_s).view(-1, 1, 1).expand_as(error)
        speed = target.norm(dim=1) * cell_m / seconds.clamp_min(1e-9)
        car = (covered[:, 0] >= 0.5) & (seconds > 0)
        moving = car & (speed >= SPEED_BINS[0])
        index = tau.long().clamp(0, TAU_CAP).view(-1, 1, 1).expand_as(error)
        self.by_tau.index_add_(0, index[moving], torch.stack([error[moving], torch.ones_like(error[moving])], 1).double())
        parked = car & ~moving
        self.parked += torch.stack([error[parked].double().sum(), parked.sum().double()])
        edges = torch.tensor(SPEED_BINS[1:], dtype=speed.dtype, device=speed.device)
        bins = torch.bucketize(speed[moving], edges, right=True)
        rows = torch.stack([error[moving].double(), (error / seconds.clamp_min(1e-9))[moving].double(),
                            torch.ones_like(error[moving]).double()], 1)
        self.by_speed.index_add_(0, bins, rows)

    def compute(self) -> dict[str, Tensor]:
        out: dict[str, Tensor] = {}
        total = self.by_tau.sum(0)
        if total[1] > 0:
            out["motion_error_m"] = (total[0] / total[1]).float()
        for t in torch.nonzero(self.by_tau[:, 1] > 0).flatten().tolist():
            out[f"motion_error_m@tau{t}"] = (self.by_tau[t, 0] / self.by_tau[t, 1]).float()
        if self.by_speed[:, 2].sum() > 0:
            out["velocity_error_mps"] = (self.by_speed[:, 1].sum() / self.by_speed[:, 2].sum()).float()
        labels = [f"{int(lo)}-{int(hi)}" for lo, hi in zip(SPEED_BINS[:-1], SPEED_BINS[1:], strict=True)] + [f"{int(SPEED_BINS[-1])}+"]
        for b, label in enumerate(labels):
            if self.by_speed[b, 2] > 0:
                out[f"motion_error_m@speed{label}"] = (self.by_speed[b, 0] / self.by_speed[b, 2]).float()
                out[f"velocity_error_mps@speed{label}"] = (self.by_speed[b, 1] / self.by_speed[b, 2]).float()
        if self.parked[1] > 0:
            out["motion_error_m_parked"] = (self.parked[0] / self.parked[1]).float()
        return out
