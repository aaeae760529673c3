"""The bootstrap interval over scenes: weighted AP equals AP on the replicated detections, and the
interval brackets the AP and narrows when scenes agree."""

import torch

from latcoop.evaluation.bootstrap import ap_interval, weighted_ap
from latcoop.evaluation.metrics import average_precision


def test_weighted_ap_equals_ap_of_the_replicated_detections():
    generator = torch.Generator().manual_seed(0)
    tp = torch.rand(40, generator=generator) > 0.4
    group = torch.randint(0, 3, (40,), generator=generator)
    weights = torch.tensor([2.0, 0.0, 1.0])  # scene 0 drawn twice, scene 1 not, scene 2 once
    n_gt = torch.tensor([10.0, 7.0, 5.0])
    replicated = torch.cat([tp[i : i + 1].repeat(int(weights[group[i]])) for i in range(40)])
    expected = average_precision(replicated, int((weights * n_gt).sum()))
    got = weighted_ap(tp, weights[group].unsqueeze(0).double(), (weights * n_gt).sum().view(1).double())
    torch.testing.assert_close(got[0], expected.double())


def test_interval_brackets_the_ap_and_is_a_point_for_identical_scenes():
    # four scenes with the same detections (ranked side by side) and the same ground truth
    tp = torch.tensor([True, True, False, True, False, False]).repeat_interleave(4)
    same = torch.arange(4).repeat(6)
    low, high = ap_interval(tp, same, torch.full((4,), 4.0), torch.arange(4))
    ap = average_precision(tp, 16)
    torch.testing.assert_close(low.double(), ap.double())
    torch.testing.assert_close(high.double(), ap.double())
    mixed = torch.tensor([True] * 6 + [False] * 6 + [True, False] * 3 + [False, True] * 3)
    scenes = torch.arange(4).repeat_interleave(6)  # one scene finds everything, one nothing
    low, high = ap_interval(mixed, scenes, torch.full((4,), 6.0), torch.arange(4))
    assert low < average_precision(mixed, 24) < high
