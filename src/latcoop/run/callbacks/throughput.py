"""Speed and memory of a run, measured while it runs: training samples/s, inference ms per ego frame, peak memory.

Under DDP every process times its own batches. At the end of a stage the ranks' counts are
gathered: samples and link-steps add up; training's time is the slowest rank's (they run side by
side, so samples/s is the whole run's, not rank 0's share), testing's the ranks' summed time (ms
per ego frame is what one frame costs, not halved by a second process). A spawned run (``trainer=ddp_cpu``)
trains in child processes; the gathered counts reach the main process, which writes results.json,
through ``trainer.callback_metrics`` (what Lightning's spawn launcher hands back) under
``throughput/...`` keys.

Peak memory is the run's own: on Linux the process's high-water mark (``VmHWM``) is reset when the
run's callback is made, so the jobs of a multirun, which share one process, each report their own
peak. Elsewhere it is the process's peak since it started (``ru_maxrss``). Under DDP it is the
largest of the ranks' peaks (a spawned run's main process only launches them).
"""

from __future__ import annotations

import resource
import sys
import time
from pathlib import Path
from typing import Any

import lightning as L
import torch
from lightning.pytorch.callbacks import Callback


def link_steps(batch: Any) -> int:
    """LSTM steps a recurrent compensator runs on a batch: k + tau - 1 per present link with tau > 0."""
    tau = batch.tau[batch.neighbour_mask]
    return int((tau[tau > 0] + batch.history - 1).sum())


_PROC = Path("/proc/self")


def reset_peak_memory() -> None:
    """Start the peak-memory count afresh (Linux: writing 5 to clear_refs resets VmHWM; CUDA's peak)."""
    try:
        (_PROC / "clear_refs").write_text("5")
    except OSError:
        pass  # not Linux, or not allowed: the process's peak since its start is reported instead
    if torch.cuda.is_available():
        torch.cuda.reset_peak_memory_stats()


def peak_rss_mb() -> float:
    """The resident-memory peak in MB since ``reset_peak_memory`` (else since the process started)."""
    try:
        for line in (_PROC / "status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return round(int(line.split()[1]) / 1024, 1)  # kB
    except OSError:
        pass
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # kB on Linux, bytes on macOS
    return round(rss / (1024 * 1024 if sys.platform == "darwin" else 1024), 1)


# Where the gathered counts travel from a spawned rank 0 back to the main process.
PUBLISHED = "throughput/"


class Throughput(Callback):
    """Times every train and test batch (forward, backward and optimiser step included for training)."""

    def __init__(self) -> None:
        self.counts = {"train": [0, 0.0], "test": [0, 0.0]}
        self.link_steps = 0  # training LSTM steps of learnable compensators: k + tau - 1 per link with tau > 0
        self.ranks_peak_rss_mb = 0.0  # the largest rank's peak, once gathered (DDP) or adopted (spawned run)
        self._start = 0.0
        reset_peak_memory()

    def _begin(self) -> None:
        self._start = time.perf_counter()

    def _end(self, stage: str, batch: Any) -> None:
        self.counts[stage][0] += int(getattr(batch, "batch_size", 0))
        self.counts[stage][1] += time.perf_counter() - self._start

    def on_train_batch_start(self, trainer: L.Trainer, module: L.LightningModule, batch: Any, batch_idx: int) -> None:
        self._begin()

    def on_train_batch_end(self, trainer: L.Trainer, module: L.LightningModule, outputs: Any, batch: Any, batch_idx: int) -> None:
        self._end("train", batch)
        compensator = module.compensator
        learnable = compensator.level == "feature" and not compensator.passthrough
        if learnable and hasattr(batch, "tau"):
            self.link_steps += link_steps(batch)

    def on_test_batch_start(self, trainer: L.Trainer, module: L.LightningModule, batch: Any, batch_idx: int, dataloader_idx: int = 0) -> None:
        self._begin()

    def on_test_batch_end(self, trainer: L.Trainer, module: L.LightningModule, outputs: Any, batch: Any, batch_idx: int, dataloader_idx: int = 0) -> None:
        self._end("test", batch)

    def on_train_end(self, trainer: L.Trainer, module: L.LightningModule) -> None:
        self._gather(trainer, "train")

    def on_test_end(self, trainer: L.Trainer, module: L.LightningModule) -> None:
        self._gather(trainer, "test")

    def _gather(self, trainer: L.Trainer, stage: str) -> None:
        """Under DDP, all ranks' counts of ``stage`` (samples and link-steps summed; the slowest
        rank's time for training, the summed time for testing), kept here and published in
        ``trainer.callback_metrics`` for the main process of a spawned run; also the ranks' largest
        peak memory."""
        if trainer.world_size == 1:
            return
        samples, seconds = self.counts[stage]
        links = self.link_steps if stage == "train" else 0
        local = torch.tensor([samples, seconds, links, peak_rss_mb()], dtype=torch.float64, device=trainer.strategy.root_device)
        every = trainer.strategy.all_gather(local).reshape(-1, 4).cpu()
        self.ranks_peak_rss_mb = max(self.ranks_peak_rss_mb, float(every[:, 3].max()))
        times = every[:, 1].max() if stage == "train" else every[:, 1].sum()
        samples, seconds, links = int(every[:, 0].sum()), float(times), int(every[:, 2].sum())
        self.counts[stage] = [samples, seconds]
        if stage == "train":
            self.link_steps = links
        for key, value in (("samples", samples), ("seconds", seconds), ("link_steps", links)):
            trainer.callback_metrics[f"{PUBLISHED}{stage}_{key}"] = torch.tensor(float(value))
        trainer.callback_metrics[f"{PUBLISHED}peak_rss_mb"] = torch.tensor(self.ranks_peak_rss_mb)

    def adopt(self, metrics: dict[str, Any]) -> None:
        """Take a spawned run's gathered counts from ``trainer.callback_metrics`` (main process):
        a stage this process did not time itself (its own counts are empty) uses them."""
        for stage in ("train", "test"):
            key = f"{PUBLISHED}{stage}_"
            if self.counts[stage][0] == 0 and f"{key}samples" in metrics:
                self.counts[stage] = [int(float(metrics[f"{key}samples"])), float(metrics[f"{key}seconds"])]
                if stage == "train":
                    self.link_steps = int(float(metrics[f"{key}link_steps"]))
        if f"{PUBLISHED}peak_rss_mb" in metrics:
            self.ranks_peak_rss_mb = max(self.ranks_peak_rss_mb, float(metrics[f"{PUBLISHED}peak_rss_mb"]))

    def summary(self) -> dict[str, float]:
        """The run's speed and memory figures (absent when a stage did not run)."""
        out: dict[str, float] = {}
        samples, seconds = self.counts["train"]
        if samples:
            out["train_samples_per_s"] = round(samples / seconds, 2)
            if self.link_steps:  # the compensator's unit of work (stage 2 of the two-stage recipe)
                out["train_link_steps_per_s"] = round(self.link_steps / seconds, 1)
        samples, seconds = self.counts["test"]
        if samples:
            # Test batches include the metric update; with batch size B this is time per ego frame.
            out["test_ms_per_ego_frame"] = round(1000 * seconds / samples, 2)
        out["peak_rss_mb"] = max(peak_rss_mb(), round(self.ranks_peak_rss_mb, 1))
        if torch.cuda.is_available():
            out["peak_cuda_mb"] = round(torch.cuda.max_memory_allocated() / 2**20, 1)
        return out


def run_speed(trainer: L.Trainer) -> dict[str, float]:
    """A finished run's speed figures for results.json (a spawned run's taken from what its rank 0
    published); empty without a Throughput callback."""
    throughput = next((c for c in trainer.callbacks if isinstance(c, Throughput)), None)
    if throughput is None:
        return {}
    throughput.adopt(trainer.callback_metrics)
    return throughput.summary()
