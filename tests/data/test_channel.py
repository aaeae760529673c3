"""The latency channel: reproducibility, distributions against independent oracles, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from omegaconf import OmegaConf
from scipy import stats

from latcoop.core import registry
from latcoop.core.errors import ConfigError
from latcoop.core.presets import preset as load_preset
from latcoop.latency.channel import (
    BinomialChannel,
    ExponentialChannel,
    FixedChannel,
    IdealChannel,
    PerLinkChannel,
    UniformChannel,
)


def draws(channel, n=20000, links=4):
    taus, delivered = zip(*(channel.sample(channel.generator("train", i), links) for i in range(n // links)), strict=True)
    return np.concatenate(taus), np.concatenate(delivered)


def test_same_key_same_draw_and_keys_differ():
    ch = ExponentialChannel(mean=5, max_tau=10, drop=0.2, seed=3)
    a = ch.sample(ch.generator("val", 17), 4)
    b = ExponentialChannel(mean=5, max_tau=10, drop=0.2, seed=3).sample(ch.generator("val", 17), 4)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    many = {tuple(ch.sample(ch.generator(split, i, epoch), 4)[0]) for split in ("train", "val") for i in range(20) for epoch in (0, 1)}
    assert len(many) > 20  # different (split, index, epoch) give different draws


def test_exponential_mean_matches_rounded_clipped_oracle():
    mean, max_tau = 5.0, 10
    tau, _ = draws(ExponentialChannel(mean=mean, max_tau=max_tau))
    # oracle: P(round(X) = j) from the exponential CDF, the tail collapsed onto max_tau
    edges = np.concatenate([[0.0], np.arange(0.5, max_tau, 1.0), [np.inf]])
    probs = np.diff(stats.expon(scale=mean).cdf(edges))
    expected = (np.arange(max_tau + 1) * probs).sum()
    assert tau.min() >= 0 and tau.max() <= max_tau
    assert abs(tau.mean() - expected) < 0.08
    observed = np.bincount(tau, minlength=max_tau + 1)
    assert stats.chisquare(observed, probs * len(tau)).pvalue > 1e-3


def test_binomial_uniform_fixed_ideal_per_link():
    tau, _ = draws(BinomialChannel(n=10, p=0.3))
    assert abs(tau.mean() - 3.0) < 0.06 and abs(tau.var() - 2.1) < 0.15 and tau.max() <= 10
    tau, _ = draws(UniformChannel(low=2, high=6))
    assert set(np.unique(tau)) == {2, 3, 4, 5, 6} and abs(tau.mean() - 4.0) < 0.06
    assert (draws(FixedChannel(tau=7))[0] == 7).all() and FixedChannel(tau=7).max_tau == 7
    assert (draws(IdealChannel())[0] == 0).all() and IdealChannel().max_tau == 0
    ch = PerLinkChannel(taus=[1, 2, 3])
    assert ch.sample(ch.generator("test", 0), 3)[0].tolist() == [1, 2, 3] and ch.max_tau == 3


def test_drop_rate():
    _, delivered = draws(FixedChannel(tau=1, drop=0.25))
    assert abs((~delivered).mean() - 0.25) < 0.015
    assert draws(IdealChannel(drop=0.0))[1].all()


@pytest.mark.parametrize(
    "make, words",
    [
        (lambda: FixedChannel(tau=-1), "non-negative"),
        (lambda: FixedChannel(tau=1.5), "whole number"),
        (lambda: UniformChannel(low=5, high=2), "swap"),
        (lambda: BinomialChannel(n=10, p=1.5), "probability"),
        (lambda: IdealChannel(drop=2.0), "probability"),
        (lambda: ExponentialChannel(mean=0), "positive"),
        (lambda: PerLinkChannel(taus=[]), "empty"),
    ],
)
def test_bad_arguments_are_config_errors(make, words):
    with pytest.raises(ConfigError, match=words):
        make()


def test_per_link_needs_one_tau_per_link():
    ch = PerLinkChannel(taus=[1, 2])
    with pytest.raises(ConfigError, match="exactly 3"):
        ch.sample(ch.generator("train", 0), 3)


@pytest.mark.parametrize("name", ["ideal", "fixed", "per_link", "exponential", "uniform", "binomial"])
def test_every_yaml_builds_through_the_registry(name, conf_dir):
    import latcoop.latency.channel  # noqa: F401  (registers the channel group)

    cfg = OmegaConf.to_container(load_preset("channel", name), resolve=True)  # max_tau: the root latency block
    channel = registry.build("channel", cfg)
    assert channel.max_tau >= 0
    links = len(cfg["taus"]) if name == "per_link" else 4
    tau, delivered = channel.sample(channel.generator("test", 0), links)
    assert tau.shape == (links,) and delivered.dtype == bool
