"""research/probes/modulation_probe.py: the change-weighted confidence is the share of the estimate's
change that time modulation passes on, which the plain mean of M hides."""

from __future__ import annotations

import torch
from helpers import benchmark_script


def test_change_weighted_confidence_is_the_share_of_the_change_passed_on():
    probe = benchmark_script("modulation_probe")
    stale, estimate = torch.zeros(2, 3, 4, 4), torch.zeros(2, 3, 4, 4)
    estimate[:, :, 1, 1] = 2.0  # the estimate changes one cell; M is 0.9 there and 0 elsewhere
    confidence = torch.zeros(2, 1, 4, 4)
    confidence[:, :, 1, 1] = 0.9
    out = stale + confidence * (estimate - stale)
    through, change = probe.change_weighted_confidence(out, estimate, stale)
    assert abs(through / change - 0.9) < 1e-6 and confidence.mean() < 0.06  # the plain mean says almost nothing passes
