"""``gilbert_elliott``: a link's state is carried over the scene's frames, so its recent delays
predict its next (independent channels' do not); the stationary share of congestion and each
state's drop law hold; draws are a function of the link and frame; bad settings are one line."""

from __future__ import annotations

import numpy as np
import pytest

from latcoop.core.errors import ConfigError, DataError
from latcoop.latency.channel import ExponentialChannel, GilbertElliottChannel
from latcoop.latency.channel.base import Links

FRAMES = 200


def stream(channel, scene: int, senders: int = 4, frames: int = FRAMES) -> tuple[np.ndarray, np.ndarray]:
    """tau and delivered [frames, senders] of one ego's links over a scene, frame after frame."""
    taus, kept = [], []
    for t in range(frames):
        links = Links("test", 0, scene, t, 0, np.arange(1, senders + 1))
        tau, delivered = channel.sample(channel.generator("test", scene * frames + t), senders, links)
        taus.append(tau), kept.append(delivered)
    return np.array(taus), np.array(kept)


def lag1(tau: np.ndarray) -> float:
    """Mean over links of the lag-1 autocorrelation of tau along the frames."""
    return float(np.mean([np.corrcoef(tau[:-1, j], tau[1:, j])[0, 1] for j in range(tau.shape[1])]))


def test_recent_delays_predict_the_next_unlike_an_independent_channel():
    sticky = GilbertElliottChannel(p_good_to_bad=0.05, p_bad_to_good=0.1, good_mean=1.0, bad_mean=8.0, bad_drop=0.0, max_tau=10)
    tau, _ = stream(sticky, scene=0)
    independent, _ = stream(ExponentialChannel(mean=float(tau.mean()), max_tau=10), scene=0)
    assert lag1(tau) > 0.3
    assert abs(lag1(independent)) < 0.1


def test_stationary_congestion_share_and_each_states_drop_law():
    channel = GilbertElliottChannel(p_good_to_bad=0.1, p_bad_to_good=0.3, good_drop=0.0, bad_drop=0.5, max_tau=10)
    states = np.concatenate([
        channel.states(Links("test", 0, scene, t, 0, np.arange(1, 5))) for scene in range(20) for t in range(0, 40, 5)
    ])
    assert abs(states.mean() - 0.25) < 0.05  # 0.1 / (0.1 + 0.3)
    _, delivered = stream(channel, scene=3, frames=400)
    assert abs((1 - delivered.mean()) - 0.25 * 0.5) < 0.04  # drops only when congested, half of them


def test_the_same_link_and_frame_draw_the_same_and_others_differ():
    channel = GilbertElliottChannel()
    a, b = stream(channel, scene=1, frames=30), stream(channel, scene=1, frames=30)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.array_equal(a[0], stream(channel, scene=2, frames=30)[0])
    assert not np.array_equal(channel.states(Links("test", 0, 1, 20, 0, np.arange(1, 41))), np.zeros(40))


@pytest.mark.parametrize("key, value", [("p_good_to_bad", 1.5), ("p_bad_to_good", -0.1), ("bad_drop", float("nan")), ("good_drop", 2.0)])
def test_a_probability_outside_0_1_is_one_line(key, value):
    with pytest.raises(ConfigError, match=rf"channel.{key}=.* must be a probability in \[0, 1\]"):
        GilbertElliottChannel(**{key: value})


def test_other_bad_settings_are_one_line():
    with pytest.raises(ConfigError, match="never moves"):
        GilbertElliottChannel(p_good_to_bad=0.0, p_bad_to_good=0.0)
    with pytest.raises(ConfigError, match="bad_mean=0"):
        GilbertElliottChannel(bad_mean=0)


def test_data_without_link_identity_is_refused_in_one_line():
    channel = GilbertElliottChannel()
    with pytest.raises(DataError, match="needs each sample's scene, frame and agents"):
        channel.sample(channel.generator("test", 0), 4)


def test_the_synthetic_world_hands_it_scene_frame_and_agents(preset):
    """Through the dataset: consecutive frames of one ego's link share their state."""
    from latcoop.data.synthetic.datamodule import SyntheticDataModule

    channel = GilbertElliottChannel(p_good_to_bad=0.05, p_bad_to_good=0.05, good_mean=0.5, bad_mean=9.0, bad_drop=0.0, max_tau=10)
    dm = SyntheticDataModule(channel=channel, **preset(max_tau=10))
    dm.prepare_data()
    dm.setup("test")
    data = dm.datasets["test"]
    rows = [i for i, (s, _, ego) in enumerate(data.index) if s == 0 and ego == int(data.index[0, 2])]
    tau = np.array([data[i]["tau"].numpy() for i in rows])  # [frames, J]
    assert len(rows) > 5
    assert np.mean(tau[1:] == tau[:-1]) > np.mean(tau[1:, :, None] == tau[:-1, None, :])  # a link against itself beats other links
