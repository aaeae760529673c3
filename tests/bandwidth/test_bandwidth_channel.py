"""The bandwidth channel: its latency distribution against closed forms, frame rounding, monotone in
the message size, seeding as every channel, the size read from the model config, bad input."""

from __future__ import annotations

import copy
import logging
import math

import numpy as np
import pytest
from helpers import compose_config
from omegaconf import open_dict
from scipy import stats

from latcoop.core.errors import ConfigError
from latcoop.latency.channel import BandwidthChannel
from latcoop.latency.channel.base import Channel
from latcoop.latency.message_size import message_bytes
from latcoop.run.build import build_channel, build_datamodule


def draws(channel: BandwidthChannel, n: int = 40000, links: int = 4, split: str = "train") -> tuple[np.ndarray, np.ndarray]:
    taus, delivered = zip(*(channel.sample(channel.generator(split, i), links) for i in range(n // links)), strict=True)
    return np.concatenate(taus), np.concatenate(delivered)


def latencies(channel: BandwidthChannel, n: int = 40000, links: int = 4) -> np.ndarray:
    return np.concatenate([channel.draw_latency_s(channel.generator("train", i), links) for i in range(n // links)])


def test_fixed_rate_matches_the_closed_form():
    # sigma = 0: latency = d + J with d = processing + 8 B / R and J ~ Exp(jitter), so
    # P(tau <= k) = P(J <= 0.2 k - d) = 1 - exp(-(0.2 k - d) / jitter) for 0.2 k >= d
    size, rate, processing_ms, jitter_ms, max_tau = 100_000, 10.0, 20.0, 300.0, 5
    channel = BandwidthChannel(size, rate_mbit_s=rate, rate_sigma=0.0, processing_ms=processing_ms, jitter_ms=jitter_ms, max_tau=max_tau)
    d = processing_ms / 1e3 + 8 * size / (rate * 1e6)  # 0.1 s
    cdf = np.array([1 - math.exp(-max(0.2 * k - d, 0.0) / (jitter_ms / 1e3)) for k in range(max_tau + 1)])
    expected = np.append(np.diff(cdf, prepend=0.0), 1 - cdf[-1])  # tau = 0..max_tau, then dropped
    tau, delivered = draws(channel)
    observed = np.append(np.bincount(tau[delivered], minlength=max_tau + 1), (~delivered).sum())
    assert observed[0] == 0 and expected[0] == 0  # a message never arrives in the frame it was captured
    assert stats.chisquare(observed[1:], expected[1:] * len(tau)).pvalue > 1e-3
    assert abs((~delivered).mean() - math.exp(-(0.2 * max_tau - d) / (jitter_ms / 1e3))) < 0.006  # exp(-3)


def test_rates_are_log_normal_around_the_median():
    # no queueing: rate = 8 B / (latency - processing), so ln(rate / median) / sigma ~ N(0, 1)
    size, median, sigma = 250_000, 20.0, 0.7
    channel = BandwidthChannel(size, rate_mbit_s=median, rate_sigma=sigma, processing_ms=5.0, jitter_ms=0.0)
    rate = 8 * size / (latencies(channel) - 5e-3) / 1e6
    assert stats.kstest(np.log(rate / median) / sigma, "norm").pvalue > 1e-3
    assert abs(np.median(rate) / median - 1) < 0.02


def test_mean_latency_matches_its_formula():
    channel = BandwidthChannel(300_000, rate_mbit_s=15.0, rate_sigma=0.6, processing_ms=30.0, jitter_ms=40.0)
    lat = latencies(channel)
    # E[latency] = processing + 8 B / median * exp(sigma^2 / 2) + jitter
    expected = 0.03 + 8 * 300_000 / 15e6 * math.exp(0.6**2 / 2) + 0.04
    assert channel.mean_latency_s() == pytest.approx(expected)
    assert abs(lat.mean() - expected) < 4 * lat.std() / math.sqrt(len(lat))


@pytest.mark.parametrize("frames", range(0, 11))
def test_latency_rounds_up_to_whole_frames(frames):
    # a latency of exactly k frames is usable k frames later; a hair more needs one frame more
    exact = BandwidthChannel(0, processing_ms=200.0 * frames, jitter_ms=0.0, rate_sigma=0.0, max_tau=20)
    later = BandwidthChannel(0, processing_ms=200.0 * frames + 1e-3, jitter_ms=0.0, rate_sigma=0.0, max_tau=20)
    assert (draws(exact, n=40)[0] == frames).all()
    assert (draws(later, n=40)[0] == frames + 1).all()


def test_a_larger_message_never_arrives_earlier():
    sizes = [0, 1_000, 50_000, 262_144, 1_000_000, 4_000_000]
    results = [draws(BandwidthChannel(size, max_tau=10, drop=0.1, seed=7), n=8000) for size in sizes]
    for (tau_a, ok_a), (tau_b, ok_b) in zip(results, results[1:], strict=False):
        assert (tau_a[ok_b] <= tau_b[ok_b]).all()  # where the larger arrives, the smaller was no later
        assert (ok_a | ~ok_b).all()  # the larger arrives only where the smaller did
    means = [tau[ok].mean() for tau, ok in results]
    assert means == sorted(means) and means[-1] > means[0] + 1


def test_messages_later_than_max_tau_are_dropped():
    channel = BandwidthChannel(262_144, rate_mbit_s=2.0, rate_sigma=0.5, max_tau=6, drop=0.2)
    late = np.concatenate([
        np.ceil(channel.draw_latency_s(channel.generator("train", i), 4) / 0.2 - 1e-9) > 6 for i in range(5000)
    ])
    tau, delivered = draws(channel, n=20000)
    assert tau.max() <= 6 and 0.2 < late.mean() < 0.8  # capped inside the data's reach
    assert not delivered[late].any()
    # the random loss comes on top, independently: P(delivered) = (1 - drop) * P(on time)
    assert abs(delivered[~late].mean() - 0.8) < 0.015


def test_seeding_follows_every_channel():
    channel = BandwidthChannel(100_000, seed=3, drop=0.1)
    assert type(channel).generator is Channel.generator  # (seed, split, sample, epoch), nothing else
    a = channel.sample(channel.generator("val", 17, epoch=2), 4)
    b = copy.deepcopy(channel).sample(BandwidthChannel(100_000, seed=3, drop=0.1).generator("val", 17, epoch=2), 4)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    many = {tuple(channel.draw_latency_s(channel.generator(s, i, e), 4)) for s in ("train", "val") for i in range(10) for e in (0, 1)}
    assert len(many) == 40  # every (split, index, epoch) draws anew
    other = BandwidthChannel(100_000, seed=4).draw_latency_s(BandwidthChannel(100_000, seed=4).generator("val", 17, 2), 4)
    assert not np.array_equal(channel.draw_latency_s(channel.generator("val", 17, 2), 4), other)


def test_the_size_comes_from_the_model_config(tmp_path):
    channels = {}
    for c in (0, 2):
        cfg = compose_config(["data=tiny", "channel=bandwidth", f"encoder.compression={c}"], tmp_path)
        channels[c] = build_channel(cfg)
        assert channels[c].message_bytes == message_bytes(cfg)
    assert channels[0].message_bytes == 4 * channels[2].message_bytes
    assert channels[2].mean_latency_s() < channels[0].mean_latency_s()
    assert draws(channels[2], n=4000)[0].mean() < draws(channels[0], n=4000)[0].mean()
    int8 = build_channel(compose_config(["data=tiny", "channel=bandwidth", "encoder.precision=int8"], tmp_path))
    assert int8.message_bytes < channels[0].message_bytes


def test_a_model_config_without_a_message_size_is_a_config_error(tmp_path):
    cfg = compose_config(["data=tiny", "channel=bandwidth"], tmp_path)
    with open_dict(cfg):
        del cfg.encoder["stride"]  # e.g. a plugin encoder that does not say how large its message is
    assert message_bytes(cfg) is None
    with pytest.raises(ConfigError, match="needs the bytes per message.*encoder.stride"):
        build_channel(cfg)


def test_a_data_module_samples_through_it(tmp_path):
    cfg = compose_config(["data=tiny", "channel=bandwidth", "channel.rate_mbit_s=1.0", "channel.max_tau=5"], tmp_path)
    datamodule = build_datamodule(cfg)
    datamodule.setup("test")
    dataset, channel = datamodule.datasets["test"], datamodule.channel
    assert channel.message_bytes == 64 * 16 * 16 * 4 and datamodule.reach >= 5
    seen = []
    for i in range(0, len(dataset), max(1, len(dataset) // 20)):
        item = dataset[i]
        tau, delivered = channel.sample(channel.generator("test", i), len(item["tau"]))
        assert np.array_equal(item["neighbour_mask"].numpy(), delivered)
        assert np.array_equal(item["tau"].numpy(), np.where(delivered, tau, 0))
        seen.append(delivered)
    # 65536 bytes at about 1 Mbit/s take about 0.55 s: most arrive (tau about 3), some are dropped
    assert 0.5 < np.concatenate(seen).mean() <= 1.0


BAD = [
    (dict(rate_mbit_s=0.0), "channel.rate_mbit_s=0.0", "e.g. channel.rate_mbit_s=10"),
    (dict(rate_mbit_s=-5), "channel.rate_mbit_s=-5", "e.g. channel.rate_mbit_s=10"),
    (dict(rate_mbit_s=float("nan")), "channel.rate_mbit_s=nan", "positive"),
    (dict(rate_mbit_s=float("inf")), "channel.rate_mbit_s=inf", "positive"),
    (dict(rate_sigma=-0.1), "channel.rate_sigma=-0.1", "0 turns it off"),
    (dict(processing_ms=-1.0), "channel.processing_ms=-1.0", "0 turns it off"),
    (dict(jitter_ms=-1.0), "channel.jitter_ms=-1.0", "0 turns it off"),
    (dict(max_tau=-1), "channel.max_tau=-1", "non-negative whole number"),
    (dict(message_bytes=-1), "channel.message_bytes=-1", "whole number of bytes"),
    (dict(message_bytes=None), "needs the message size", "build_channel"),
    (dict(drop=1.5), "channel.drop=1.5", "probability"),
]


@pytest.mark.parametrize(("args", "key", "fix"), BAD, ids=[str(a) for a, _, _ in BAD])
def test_bad_input_is_one_clear_line(args, key, fix):
    full = {"message_bytes": 1000, **args}
    with pytest.raises(ConfigError) as err:
        BandwidthChannel(**full)
    text = str(err.value)
    assert "\n" not in text and key in text and fix in text, text


def test_a_message_that_can_never_arrive_warns(caplog):
    with caplog.at_level(logging.WARNING, logger="latcoop"):
        channel = BandwidthChannel(262_144, rate_mbit_s=0.5, rate_sigma=0.0, max_tau=10)  # 4.2 s > 2 s
    lines = [r.getMessage() for r in caplog.records if "bandwidth" in r.getMessage()]
    assert len(lines) == 1 and "every message will be dropped" in lines[0] and "\n" not in lines[0]
    assert not draws(channel, n=400)[1].any()
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="latcoop"):
        BandwidthChannel(262_144, rate_mbit_s=0.1, rate_sigma=0.5, max_tau=10)  # possible, but barely
        BandwidthChannel(262_144, rate_mbit_s=10.0, max_tau=10)  # fine: no warning
    lines = [r.getMessage() for r in caplog.records if "bandwidth" in r.getMessage()]
    assert len(lines) == 1 and "at most" in lines[0]
