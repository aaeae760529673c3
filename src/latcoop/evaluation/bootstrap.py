"""A bootstrap interval of BEV AP over groups of frames (the test split's scenes).

Frames of one scene share traffic, so they are not independent samples: the interval resamples
whole scenes with replacement (``resamples`` times, fixed seed) and recomputes the all-point AP of
the globally ranked detections with each scene counted as often as it was drawn. With the default
world's 6 test scenes the interval is wide; that is what the data can tell.
"""

from __future__ import annotations

import torch
from torch import Tensor

RESAMPLES = 500
SEED = 0


def weighted_ap(tp: Tensor, weight: Tensor, n_gt: Tensor) -> Tensor:
    """All-point AP per row: ``tp`` [N] flags of the ranked detections (best first), ``weight`` [R, N]
    each detection's multiplicity in resample r, ``n_gt`` [R] the ground truth counted in it."""
    tp = tp.to(weight.dtype)
    tp_cum = (weight * tp).cumsum(1)
    fp_cum = (weight * (1 - tp)).cumsum(1)
    recall = tp_cum / n_gt.clamp_min(1e-12).unsqueeze(1)
    precision = tp_cum / (tp_cum + fp_cum).clamp_min(1e-12)
    r = weight.shape[0]
    zero, one = recall.new_zeros(r, 1), recall.new_ones(r, 1)
    mrec = torch.cat([zero, recall, one], 1)
    mpre = torch.cat([zero, precision, zero], 1).flip(1).cummax(1).values.flip(1)
    return ((mrec[:, 1:] - mrec[:, :-1]) * mpre[:, 1:]).sum(1) * (n_gt > 0)


def ap_interval(
    ranked_tp: Tensor, det_group: Tensor, gt_count: Tensor, gt_group: Tensor, level: float = 0.95,
    resamples: int = RESAMPLES,
) -> tuple[Tensor, Tensor]:
    """(low, high) of the AP's ``level`` bootstrap interval. ``ranked_tp`` [N] and ``det_group``
    [N]: the ranked detections' flags and groups; ``gt_count`` [F] and ``gt_group`` [F]: each
    frame's ground-truth count and group."""
    groups, det_index = torch.unique(torch.cat([gt_group, det_group]), return_inverse=True)
    frame_index, det_index = det_index[: len(gt_group)], det_index[len(gt_group):]
    g = len(groups)
    generator = torch.Generator().manual_seed(SEED)
    draws = torch.randint(0, g, (resamples, g), generator=generator)
    counts = torch.zeros(resamples, g, dtype=torch.float64).scatter_add_(1, draws, torch.ones_like(draws, dtype=torch.float64))
    per_group_gt = torch.zeros(g, dtype=torch.float64).index_add_(0, frame_index.cpu(), gt_count.cpu().to(torch.float64))
    aps = weighted_ap(ranked_tp.cpu(), counts[:, det_index.cpu()], counts @ per_group_gt)
    tail = (1 - level) / 2
    return torch.quantile(aps, tail), torch.quantile(aps, 1 - tail)
