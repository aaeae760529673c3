"""``latcoop stream``: each message arrives when its own delay says; with a fixed delay and no
drops the stream's samples are the window test's (so its AP is the window AP); a channel with drops
and random delays makes messages late and links age; the run records timing and message shares."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from latcoop.cli.main import main
from latcoop.data.synthetic.dataset import SyntheticCollabDataset
from latcoop.data.world.timing import FRAME_US, capture_us
from latcoop.latency.channel import ExponentialChannel, FixedChannel
from latcoop.latency.schedule import Schedule, draw_schedule, message_shares, received

F = FRAME_US  # microseconds per frame: a synchronised world's capture instants are multiples of it


def test_a_link_holds_the_newest_captures_that_have_arrived():
    # captures 0..5 on one link: delays 1, 4, 1, 1, dropped, 1 -> arrivals 1, 5, 3, 4, inf, 6
    arrival = np.array([[1, 5, 3, 4, np.inf, 6]], dtype=float) * F
    schedule = Schedule(arrival, np.isfinite(arrival))
    frames, present = received(schedule, 4, 4 * F, 3)
    assert present.tolist() == [True] and frames.tolist() == [[0, 2, 3]]  # capture 1 has not arrived yet
    frames, _ = received(schedule, 5, 5 * F, 3)
    assert frames.tolist() == [[1, 2, 3]]  # capture 1 arrives at 5, after 2 and 3: out of order
    assert received(schedule, 5, 5 * F - 1, 3)[0].tolist() == [[0, 2, 3]]  # a microsecond early: not yet
    frames, present = received(Schedule(np.full((1, 6), np.inf), np.zeros((1, 6), bool)), 5, 5 * F, 3)
    assert present.tolist() == [False]
    used = np.zeros((1, 6), dtype=bool)
    for t in range(1, 6):
        f, p = received(schedule, t, t * F, 3)
        used[0, f[0, -1]] |= bool(p[0])
    shares = message_shares(schedule, used, first=1, span_us=(F, 6 * F))
    assert shares == {"used": 3, "late": 1, "dropped": 1}  # 0, 2, 3 used; 1 late; 4 lost


def test_fixed_delay_streams_are_the_window_samples(tiny_test_split):
    """Every sample of the stream equals the window dataset's sample of that ego frame."""
    data = tiny_test_split(FixedChannel(tau=2))
    first = data.reach + data.history - 1
    for i, (s, t, ego) in enumerate(data.index):
        neighbours = np.delete(np.arange(data.scenes[s]["bev"].shape[0]), ego)
        capture = capture_us(data.scenes[s])
        schedule = draw_schedule(data.channel, data.split, int(s), int(ego), neighbours, capture[neighbours])
        frames, present = received(schedule, int(t), int(capture[ego, t]), data.history)
        stream, window = data.sample(i, 0, frames, present), data[i]
        for key, value in window.items():
            if isinstance(value, torch.Tensor):
                assert torch.equal(stream[key], value), key
        assert int(t) >= first


def test_random_delays_make_messages_late_and_links_age(tiny_test_split):
    data = tiny_test_split(ExponentialChannel(mean=2.0, max_tau=6, drop=0.2, seed=3))
    s, ego = 0, int(data.index[0, 2])
    neighbours = np.delete(np.arange(data.scenes[s]["bev"].shape[0]), ego)
    frames_in_scene = data.scenes[s]["bev"].shape[1]
    schedule = draw_schedule(data.channel, data.split, s, ego, neighbours, capture_us(data.scenes[s])[neighbours])
    assert not schedule.delivered.all()
    ages = [t - received(schedule, t, t * F, 3)[0][:, -1] for t in range(8, frames_in_scene)]
    assert len({int(a) for age in ages for a in age}) > 2  # ages vary along the stream


@pytest.fixture
def tiny_test_split(preset):
    from latcoop.data.synthetic.datamodule import SyntheticDataModule

    def make(channel):
        dm = SyntheticDataModule(channel=channel, **preset(max_tau=6))
        dm.prepare_data()
        dm.setup("test")
        return dm.datasets["test"]

    return make


def test_the_command_equals_the_window_test_and_records_the_stream(isolated_runs, tmp_path):
    # three steps score a little above 0 when every box is kept: the AP compared is a real ranking
    short = ["data=tiny", "logger=none", "trainer.max_epochs=1", "trainer.limit_train_batches=3", "trainer.limit_val_batches=1",
             "head.score_threshold=0.001", "test_after_fit=false"]
    assert main(["fit", *short, f"hydra.run.dir={tmp_path / 'trained'}"]) == 0
    ckpt = tmp_path / "trained" / "checkpoints" / "last.ckpt"
    fixed = ["channel=fixed", "channel.tau=2", f"ckpt_path={ckpt}", "logger=none"]
    assert main(["test", *fixed, f"hydra.run.dir={tmp_path / 'window'}"]) == 0
    assert main(["stream", *fixed, f"hydra.run.dir={tmp_path / 'stream'}"]) == 0
    window = json.loads((tmp_path / "window" / "results.json").read_text())["metrics"]
    stream = json.loads((tmp_path / "stream" / "results.json").read_text())
    assert window["test/ap@0.3"] > 0
    for key in ("test/ap@0.3", "test/ap@0.5", "test/ap@0.7", "test/frames"):
        assert stream["metrics"][key] == pytest.approx(window[key], abs=1e-6), key
    assert stream["task"] == "stream" and stream["metrics"]["stream/used_share"] == 1.0
    assert stream["metrics"]["stream/ms_per_frame"] > 0 and stream["metrics"]["stream/real_time_factor"] > 0
    assert main(["stream", f"ckpt_path={ckpt}", "logger=none", "channel=gilbert_elliott", "channel.max_tau=6",
                 f"hydra.run.dir={tmp_path / 'bursty'}"]) == 0
    bursty = json.loads((tmp_path / "bursty" / "results.json").read_text())["metrics"]
    assert bursty["stream/dropped_share"] > 0 and bursty["stream/mean_age_frames"] > 0
    # the validation split, to choose a design on: the same equivalence with `latcoop validate`
    assert main(["validate", *fixed, f"hydra.run.dir={tmp_path / 'val_window'}"]) == 0
    assert main(["stream", *fixed, "stream_split=val", f"hydra.run.dir={tmp_path / 'val_stream'}"]) == 0
    val_window = json.loads((tmp_path / "val_window" / "results.json").read_text())["metrics"]
    val_stream = json.loads((tmp_path / "val_stream" / "results.json").read_text())["metrics"]
    for key in ("val/ap@0.5", "val/frames"):
        assert val_stream[key] == pytest.approx(val_window[key], abs=1e-6), key
    assert main(["stream", *fixed, "stream_split=train", f"hydra.run.dir={tmp_path / 'bad'}"]) == 2
    # sensor phases and real-valued delays: the stream's samples carry ages that are not whole frames
    ages = []
    original = SyntheticCollabDataset.sample

    def spy(self, *args):
        item = original(self, *args)
        ages.append(item["history_age"][item["neighbour_mask"]])
        return item

    SyntheticCollabDataset.sample = spy
    try:
        assert main(["stream", f"ckpt_path={ckpt}", "logger=none", "data.timing.phase=random", "channel=exponential",
                     "channel.continuous=true", "channel.mean=1.5", "channel.max_tau=6", f"hydra.run.dir={tmp_path / 'phased'}"]) == 0
    finally:
        SyntheticCollabDataset.sample = original
    frames = torch.cat(ages).double() / 0.2
    assert ((frames - frames.round()).abs() > 1e-3).float().mean() > 0.5  # most ages fall between frame ticks


def test_a_compensator_with_memory_reads_more_received_messages(isolated_runs, tmp_path):
    """``kalman`` with memory=5 filters over each link's 5 newest arrived captures in a stream."""
    from latcoop.model.pipelines.late import LatePipeline

    assert main(["fit", "data=tiny", "logger=none", "trainer=debug", "fuser=single", f"hydra.run.dir={tmp_path / 'single'}"]) == 0
    seen = []
    original = LatePipeline.detect

    def spy(self, batch, out):
        seen.append((batch.history, batch.history_age[batch.neighbour_mask].tolist()))
        return original(self, batch, out)

    LatePipeline.detect = spy
    try:
        assert main(["stream", f"ckpt_path={tmp_path / 'single' / 'checkpoints' / 'last.ckpt'}", "method=late_kalman",
                     "compensator.memory=5", "channel=fixed", "channel.tau=1", "logger=none",
                     f"hydra.run.dir={tmp_path / 'stream'}"]) == 0
    finally:
        LatePipeline.detect = original
    assert seen and all(k == 5 for k, _ in seen)
    # the five newest captures, one frame (0.2 s) apart, the newest 1 frame old: ages in seconds
    assert seen[0][1][0] == pytest.approx([1.0, 0.8, 0.6, 0.4, 0.2])
