"""``latcoop stream``: the test split played as a deployed ego lives it.

Each test scene is played once per ego, frame after frame at the world's frame rate. Every message
(one sender, one capture) gets its own delay from the channel at its capture frame and arrives that
long after its capture instant unless dropped (``latcoop.latency.schedule``; whole or real-valued
delays, capture instants at the frame ticks or at each agent's sensor phase, ``data.timing``); at
each ego frame the model sees, per link, the k newest captures that have arrived by the ego's
capture instant, and the age of the newest is that link's latency. A
message overtaken by a newer one is never used (late); a link that receives nothing new ages.
Window-only compensators run unchanged; one that keeps state across ego frames declares it as
``memory`` (the received messages per link it keeps, reset at each stream's start: ``kalman``
filters over its last ``memory`` received captures at their real intervals). With a fixed delay
and no drops the stream's samples are the window test's, so its AP is the window AP
(``tests/data/test_stream.py``).

Beside AP it reports the model's wall time per ego frame (forward pass and decoding, one frame at
a time, as deployed; the data's rendering excluded) against the frame period (the real-time
factor: above 1 keeps up), and the share of messages used, late and dropped.
"""

from __future__ import annotations

import time
from collections import defaultdict
from typing import Any

import numpy as np
import torch

from latcoop.core.errors import ConfigError, DataError
from latcoop.data.collate import collate
from latcoop.data.progress import progress
from latcoop.data.world.timing import FRAME_US, capture_us
from latcoop.latency.frames import FRAME_S
from latcoop.latency.schedule import draw_schedule, message_shares, received

SPLITS = {"test": "test", "val": "validate"}  # stream_split -> the data module's stage


def play(job: Any, checkpoint: dict | None) -> dict[str, float]:
    """Play the test split (or, ``stream_split=val``, the validation split: to choose a design) as a
    stream through ``job``'s model; its metrics (``test/`` or ``val/`` AP and ``stream/`` timing and
    message shares)."""
    datamodule, model = job.datamodule, job.model
    split = job.cfg.get("stream_split", "test")
    if split not in SPLITS:
        raise ConfigError(f"stream_split={split!r}: latcoop stream plays {' or '.join(SPLITS)}.")
    datamodule.setup(SPLITS[split])
    dataset = getattr(datamodule, "datasets", {}).get(split)
    if dataset is None or not hasattr(dataset, "sample"):
        raise DataError(
            f"latcoop stream plays the scenes of a synthetic world in time order; data={job.cfg.data.name} "
            "has no such scenes. Use data=default (or another synthetic world)."
        )
    if checkpoint is not None:
        model.load_state_dict(checkpoint["state_dict"])
    device = torch.device("cuda" if torch.cuda.is_available() and job.cfg.trainer.get("accelerator") in ("auto", "gpu", "cuda") else "cpu")
    model.to(device).eval()
    metric = model.metrics[split]
    metric.reset()
    streams: dict[tuple[int, int], list[int]] = defaultdict(list)
    for i, (s, _t, ego) in enumerate(dataset.index):  # (scene, ego) -> its samples in time order
        streams[(int(s), int(ego))].append(i)
    first = dataset.first
    # a compensator's state across ego frames: the last `memory` messages per link it keeps
    # (``kalman``'s), else the window's k
    keep = max(dataset.history, int(getattr(model.compensator, "memory", 0) or 0))
    counts: dict[str, int] = defaultdict(int)
    walls, ages = [], []
    for (s, ego), rows in progress(list(streams.items()), "stream", total=len(streams)):
        capture = capture_us(dataset.scenes[s])
        neighbours = np.delete(np.arange(capture.shape[0]), ego)
        schedule = draw_schedule(dataset.channel, dataset.split, s, ego, neighbours, capture[neighbours])
        used = np.zeros_like(schedule.delivered)
        for i in sorted(rows, key=lambda r: int(dataset.index[r, 1])):
            t = int(dataset.index[i, 1])
            captures, present = received(schedule, t, int(capture[ego, t]), keep)
            used[np.flatnonzero(present), captures[present, -1]] = True
            ages.extend(((capture[ego, t] - capture[neighbours[present], captures[present, -1]]) / FRAME_US).tolist())
            batch = collate([dataset.sample(i, 0, captures, present)]).to(device)
            start = time.perf_counter()
            with torch.no_grad():
                detections = model.detect(batch, model(batch))
            if device.type == "cuda":
                torch.cuda.synchronize()
            walls.append(time.perf_counter() - start)
            metric.update(detections, batch.gt_boxes, batch.gt_mask, torch.as_tensor(batch.meta["index"]), batch.meta["scene"])
        end = capture[ego, -1] + FRAME_US  # the ego's next capture after the scene's last frame
        for key, value in message_shares(schedule, used, first, (int(capture[ego, first]), int(end))).items():
            counts[key] += value
    metrics = {f"{split}/{k}": float(v) for k, v in metric.compute().items()}
    metrics[f"{split}/frames"] = float(metric.frames())
    messages = max(1, sum(counts.values()))
    wall = np.asarray(walls)
    metrics.update({
        "stream/ms_per_frame": float(wall.mean() * 1e3),
        "stream/ms_per_frame_p95": float(np.percentile(wall, 95) * 1e3),
        "stream/real_time_factor": float(FRAME_S / wall.mean()),
        "stream/threads": float(torch.get_num_threads()),
        "stream/mean_age_frames": float(np.mean(ages)) if ages else float("nan"),
        **{f"stream/{k}_share": v / messages for k, v in counts.items()},
    })
    return metrics
