"""Feature-space skill: 1 - MSE(estimate) / MSE(stale), per latency and region, against a direct count."""

import pytest
import torch

from latcoop.evaluation.skill import FeatureSkill, squared_errors


def _links(seed: int, e: int = 6):
    g = torch.Generator().manual_seed(seed)
    target = torch.randn(e, 4, 5, 5, generator=g)
    stale = target + torch.randn(e, 4, 5, 5, generator=g)
    estimate = target + 0.5 * torch.randn(e, 4, 5, 5, generator=g)
    moving = (torch.rand(e, 1, 5, 5, generator=g) > 0.7).float()
    tau = torch.tensor([0, 1, 1, 3, 3, 3])[:e]
    return estimate, stale, target, moving, tau


def test_skill_per_tau_and_region_matches_a_direct_computation():
    metric = FeatureSkill()
    estimate, stale, target, moving, tau = _links(0)
    confidence = torch.rand(len(tau), 1, 5, 5, generator=torch.Generator().manual_seed(5))
    half = 3  # two updates: sums accumulate across batches
    for part in (slice(0, half), slice(half, None)):
        metric.update(
            tau[part],
            squared_errors(estimate[part], target[part], moving[part]),
            squared_errors(stale[part], target[part], moving[part]),
            confidence[part],
            moving[part],
        )
    out = metric.compute()

    def direct(rows, region):
        w = {"all": torch.ones_like(moving), "moving": moving, "static": 1 - moving}[region][rows]
        err = ((estimate[rows] - target[rows]) ** 2 * w).sum()
        base = ((stale[rows] - target[rows]) ** 2 * w).sum()
        return (1 - err / base).item()

    for region in ("all", "moving", "static"):
        assert out[f"skill_{region}"].item() == pytest.approx(direct(tau > 0, region), rel=1e-5)
        for t in (1, 3):
            assert out[f"skill_{region}@tau{t}"].item() == pytest.approx(direct(tau == t, region), rel=1e-5)
    assert "skill_all@tau0" not in out

    def mean_confidence(rows, region):  # M averaged over the region's cells of these links
        w = {"all": torch.ones_like(moving), "moving": moving, "static": 1 - moving}[region][rows]
        return ((confidence[rows] * w).sum() / w.sum()).item()

    for suffix, region in (("", "all"), ("_moving", "moving"), ("_static", "static")):
        assert out[f"confidence{suffix}"].item() == pytest.approx(mean_confidence(tau > 0, region), rel=1e-5)
        for t in (1, 3):
            assert out[f"confidence{suffix}@tau{t}"].item() == pytest.approx(mean_confidence(tau == t, region), rel=1e-5)
    assert "confidence@tau0" not in out


def test_confidence_without_known_motion_has_only_an_overall_mean():
    estimate, stale, target, _, tau = _links(3)
    metric = FeatureSkill()
    confidence = torch.full((len(tau), 1, 5, 5), 0.25)
    metric.update(tau, squared_errors(estimate, target, None), squared_errors(stale, target, None), confidence)
    out = metric.compute()
    assert out["confidence"].item() == pytest.approx(0.25) and torch.isnan(out["confidence_moving"])


def test_stale_estimate_has_zero_skill_and_the_target_one():
    estimate, stale, target, moving, tau = _links(1)
    for value, expected in ((stale, 0.0), (target, 1.0)):
        metric = FeatureSkill()
        metric.update(tau, squared_errors(value, target, moving), squared_errors(stale, target, moving))
        out = metric.compute()
        assert out["skill_moving"].item() == pytest.approx(expected, abs=1e-6)
        assert "confidence" not in out


def test_unknown_motion_gives_nan_regions_but_an_overall_skill():
    estimate, stale, target, _, tau = _links(2)
    metric = FeatureSkill()
    metric.update(tau, squared_errors(estimate, target, None), squared_errors(stale, target, None))
    out = metric.compute()
    assert out["skill_all"] > 0 and torch.isnan(out["skill_moving"])
