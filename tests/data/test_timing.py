"""Sensor phases and real-valued latency: each agent captures at its own instants, the world is
rendered and its ground truth taken at them, a message's age is real (seconds), and a
synchronised world with whole-frame delays gives exactly the samples it gave before."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from latcoop.core.errors import ConfigError, DataError
from latcoop.data.groundtruth import ground_truth
from latcoop.data.world.boxes import to_frame, wrap
from latcoop.data.world.config import world_config
from latcoop.data.world.timing import FRAME_US, TimingConfig, check_capture_us, draw_capture_us, traffic_at
from latcoop.latency.channel import ExponentialChannel, FixedChannel
from latcoop.model.pipelines.base import link_tau, received_gaps


def test_capture_instants_follow_each_agents_phase_and_jitter():
    rng = np.random.default_rng(0)
    assert (draw_capture_us(TimingConfig(), 3, 5, rng) == np.arange(5) * FRAME_US).all()
    fixed = draw_capture_us(TimingConfig(phase=[0.0, 0.25, 0.5]), 3, 4, rng)
    assert fixed[:, 1].tolist() == [FRAME_US, 150_000, 100_000]  # 0, 50 and 100 ms before the tick of frame 1
    random = draw_capture_us(TimingConfig(phase="random"), 4, 6, rng)
    offset = np.arange(6) * FRAME_US - random  # one phase per agent, the same at every frame
    assert (offset == offset[:, :1]).all() and ((offset >= 0) & (offset < FRAME_US)).all()
    assert len(set(offset[:, 0].tolist())) == 4
    jittered = draw_capture_us(TimingConfig(jitter=0.2), 2, 50, rng)
    step = np.diff(jittered, axis=1)
    assert step.min() >= 0.6 * FRAME_US - 1 and step.max() <= 1.4 * FRAME_US + 1 and step.std() > 0
    check_capture_us(jittered, "here")  # increasing: accepted


def test_traffic_between_frames_is_interpolated_and_exact_at_the_ticks():
    boxes = np.array([[[0.0, 0.0, 4.0, 2.0, np.pi - 0.1]], [[2.0, 1.0, 4.0, 2.0, -np.pi + 0.1]]])  # [T=2, N=1, 5]
    assert np.allclose(traffic_at(boxes, np.array([0, FRAME_US])), boxes)
    half = traffic_at(boxes, np.array(FRAME_US // 2))[0]
    assert np.allclose(half[:2], [1.0, 0.5])
    assert abs(wrap(np.array(half[4] - np.pi))) < 1e-9  # yaw along the shorter arc, across +-pi


def test_capture_times_that_go_back_are_one_line():
    with pytest.raises(DataError, match="agent 1's capture time goes back in time at frame 2") as err:
        check_capture_us(np.array([[0, 200_000, 400_000], [0, 200_000, 150_000]]), "test scene 0")
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(
    "timing, message",
    [
        ({"phase": [0.0, 1.0]}, "in \\[0, 1\\)"),
        ({"phase": [0.1, -0.2]}, "in \\[0, 1\\)"),
        ({"phase": "sometimes"}, "synchronised or random"),
        ({"jitter": 0.5}, "go back in time"),
        ({"jitter": float("nan")}, "jitter"),
        ({"phase": [0.1, 0.2]}, "2 phases for"),
    ],
)
def test_bad_timing_is_one_line(timing, message):
    with pytest.raises(ConfigError, match=message) as err:
        world_config(timing=timing)
    assert "\n" not in str(err.value)


def test_a_synchronised_world_keeps_its_cache_key(preset):
    sections = {k: v for k, v in preset("default").items() if k in ("frames", "town", "traffic", "agents", "lidar", "grid")}
    default = world_config(**sections)
    assert world_config(**sections, timing={"phase": "synchronised", "jitter": 0.0}).key() == default.key()
    assert default.key() == "16b794ffa014fa31"  # data=default's cache (and results' world) before sensors had phases
    assert world_config(**sections, timing={"phase": "random"}).key() != default.key()


@pytest.mark.parametrize("delay", [float("nan"), -0.5, float("inf")])
def test_negative_or_nan_delays_are_one_line(delay):
    with pytest.raises(ConfigError, match="finite, non-negative delay") as err:
        FixedChannel(tau=delay, continuous=True)
    assert "\n" not in str(err.value)


def test_a_fractional_delay_in_whole_frames_names_the_switch():
    with pytest.raises(ConfigError, match="channel.continuous=true") as err:
        FixedChannel(tau=0.5)
    assert "\n" not in str(err.value)


@pytest.fixture
def split(preset):
    from latcoop.data.synthetic.datamodule import SyntheticDataModule

    def make(channel, **timing):
        dm = SyntheticDataModule(channel=channel, **preset(max_tau=4, timing=timing or None))
        dm.prepare_data()
        dm.setup("test")
        return dm.datasets["test"]

    return make


def test_whole_frames_on_synchronised_sensors_are_todays_samples(split):
    data = split(ExponentialChannel(mean=1.5, max_tau=4, seed=1))
    k = data.history
    for i in range(0, len(data), 7):
        s, t, ego = (int(v) for v in data.index[i])
        sample = data[i]
        tau = sample["tau"].numpy()
        frames = t - tau[:, None] - np.arange(k - 1, -1, -1)[None, :]  # the window's frames before real time
        n = data.scenes[s]["bev"].shape[1]
        neighbours = np.delete(np.arange(data.scenes[s]["bev"].shape[0]), ego)
        assert (sample["history_key"].numpy() == data.frame_offset[s] + neighbours[:, None] * n + frames).all()
        assert torch.allclose(sample["history_age"], torch.from_numpy((t - frames) * 0.2).float())


def test_a_sub_frame_delay_on_synchronised_sensors_costs_a_whole_frame(split):
    data = split(FixedChannel(tau=0.5, continuous=True))  # 100 ms
    sample = data[0]
    assert sample["tau"].tolist() == [1] * len(sample["tau"])  # frame t arrives 100 ms after the ego's t
    assert torch.allclose(sample["history_age"][:, -1], torch.tensor(0.2))


def test_with_phases_ages_are_real_and_ground_truth_is_at_the_egos_instant(split):
    data = split(FixedChannel(tau=0.5, continuous=True), phase="random", jitter=0.1)
    scene = data.scenes[0]
    capture = scene["capture_us"]
    for i in range(0, len(data), 5):
        s, t, ego = (int(v) for v in data.index[i])
        if s:
            break
        sample = data[i]
        age = sample["history_age"][:, -1].double().numpy()
        # the newest message that has arrived: at least 100 ms old, and its successor not yet there
        assert (age >= 0.1 - 1e-6).all() and (age < 0.1 + 0.2 * 1.2 + 1e-6).all()
        boxes, mask = ground_truth(scene, np.array([ego]), np.array([t]), data.world.grid.range, data.gt_rule)
        cars = traffic_at(scene["car_boxes"], capture[ego, t])
        expected = to_frame(cars, scene["agent_pose"][ego, t].astype(np.float64))
        assert np.allclose(boxes[0][mask[0]], expected[mask[0]], atol=1e-4)
    assert len({round(float(a), 4) for a in data[0]["history_age"][:, -1]}) > 1  # phases differ per sender
    vehicles = np.flatnonzero(scene["agent_car"] >= 0)
    own = scene["agent_cars"][vehicles, :, scene["agent_car"][vehicles]][..., [0, 1, 4]]
    assert np.allclose(scene["agent_pose"][vehicles], own)  # each vehicle's sensor rides its car at its instant


def test_a_capture_after_the_egos_present_is_one_line(split):
    data = split(FixedChannel(tau=1), phase=[0.0, 0.0, 0.5])
    s, t, ego = (int(v) for v in data.index[0])
    frames = np.full((2, data.history), t + 1)  # frames after the ego's present
    with pytest.raises(DataError, match="after ego .*'s present") as err:
        data.sample(0, 0, frames, np.ones(2, dtype=bool))
    assert "\n" not in str(err.value)


def test_compensators_that_read_real_ages_get_them_others_whole_frames(split):
    from latcoop.components.compensators.kalman import KalmanCompensator
    from latcoop.components.compensators.syncnet import SyncNet
    from latcoop.data.collate import collate

    data = split(FixedChannel(tau=0.5, continuous=True), phase="random")
    batch = collate([data[0], data[1]])
    real = link_tau(batch, KalmanCompensator())
    assert real.dtype == torch.float32 and not torch.equal(real, real.round())
    assert torch.allclose(real, batch.history_age[..., -1][batch.neighbour_mask] / 0.2)
    assert link_tau(batch, SyncNet.__new__(SyncNet)).dtype == torch.long  # the recurrent roll-out counts whole frames
    gaps = received_gaps(batch, data.history)
    assert torch.allclose(gaps[:, 1:], torch.ones_like(gaps[:, 1:]), atol=1e-3)  # consecutive captures, no jitter
