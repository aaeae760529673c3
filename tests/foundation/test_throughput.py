"""The run's speed figures: samples/s, and the compensator's link-steps/s in stage 2."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from latcoop.run.callbacks.throughput import Throughput, peak_rss_mb


def _batch(tau, mask, history=3):
    return SimpleNamespace(tau=torch.tensor(tau), neighbour_mask=torch.tensor(mask), history=history, batch_size=len(tau))


def test_link_steps_count_k_plus_tau_minus_one_per_rolled_link():
    callback = Throughput()
    learnable = SimpleNamespace(compensator=SimpleNamespace(level="feature", passthrough=False))
    for batch in (_batch([[0, 2], [5, 1]], [[True, True], [True, False]]), _batch([[3, 3]], [[True, True]])):
        callback.on_train_batch_start(None, learnable, batch, 0)
        callback.on_train_batch_end(None, learnable, None, batch, 0)
    # rolled links: tau 2 and 5 (tau 0 rolls nothing; the tau-1 link is absent), then 3 and 3
    assert callback.link_steps == (3 + 2 - 1) + (3 + 5 - 1) + 2 * (3 + 3 - 1)
    summary = callback.summary()
    assert summary["train_samples_per_s"] > 0 and summary["train_link_steps_per_s"] > summary["train_samples_per_s"]


def test_no_link_steps_without_a_learnable_compensator():
    callback = Throughput()
    batch = _batch([[4, 4]], [[True, True]])
    for compensator in (SimpleNamespace(level="feature", passthrough=True), SimpleNamespace(level="detection")):
        module = SimpleNamespace(compensator=compensator)
        callback.on_train_batch_start(None, module, batch, 0)
        callback.on_train_batch_end(None, module, None, batch, 0)
    assert callback.link_steps == 0 and "train_link_steps_per_s" not in callback.summary()


def test_ranks_counts_are_gathered_and_reach_the_main_process_of_a_spawned_run():
    """Under DDP the figures are the whole run's: samples and link-steps summed over ranks, the
    slowest rank's time; a spawned run's main process takes them from the published metrics."""
    rank0 = Throughput()
    rank0.counts["train"], rank0.link_steps = [8, 2.0], 40
    other = torch.tensor([8.0, 4.0, 24.0, 1e6])  # rank 1: as many samples, slower, fewer link-steps, 1e6 MB at most
    strategy = SimpleNamespace(root_device=torch.device("cpu"), all_gather=lambda local: torch.stack([local, other]))
    trainer = SimpleNamespace(world_size=2, strategy=strategy, callback_metrics={})
    rank0.on_train_end(trainer, None)
    assert rank0.counts["train"] == [16, 4.0] and rank0.link_steps == 64
    summary = rank0.summary()
    assert summary["train_samples_per_s"] == 4.0 and summary["train_link_steps_per_s"] == 16.0
    assert summary["peak_rss_mb"] == 1e6  # the ranks' largest peak

    main = Throughput()  # the main process of a spawned run timed nothing itself
    assert "train_samples_per_s" not in main.summary()
    main.adopt(trainer.callback_metrics)
    assert main.summary()["train_samples_per_s"] == 4.0 and main.summary()["train_link_steps_per_s"] == 16.0
    assert main.summary()["peak_rss_mb"] == 1e6
    timed = Throughput()  # a process that timed the stage keeps its own figures
    timed.counts["train"] = [10, 1.0]
    timed.adopt(trainer.callback_metrics)
    assert timed.summary()["train_samples_per_s"] == 10.0

    # testing: what one ego frame costs, 6 s over 12 frames on two ranks, not halved by the second
    rank0.counts["test"] = [6, 2.0]
    other = torch.tensor([6.0, 4.0, 0.0, 1.0])
    rank0.on_test_end(trainer, None)
    assert rank0.summary()["test_ms_per_ego_frame"] == 500.0
    main.adopt(trainer.callback_metrics)
    assert main.summary()["test_ms_per_ego_frame"] == 500.0
    single = Throughput()  # one process: nothing to gather, nothing published
    single.counts["train"] = [4, 1.0]
    alone = SimpleNamespace(world_size=1, callback_metrics={})
    single.on_train_end(alone, None)
    assert alone.callback_metrics == {} and single.summary()["train_samples_per_s"] == 4.0


@pytest.mark.skipif(not Path("/proc/self/clear_refs").exists(), reason="the per-run peak needs Linux's /proc")
def test_peak_memory_is_the_runs_own_not_the_processs():
    """A multirun's jobs share one process: each run's callback starts the peak afresh."""
    block = np.ones(400 * 2**20 // 8)  # 400 MB, touched
    del block
    earlier = Throughput().summary()["peak_rss_mb"]  # made after the block was freed
    block = np.ones(400 * 2**20 // 8)
    with_block = peak_rss_mb()
    del block
    assert with_block - earlier > 300
    assert Throughput().summary()["peak_rss_mb"] < with_block - 300
