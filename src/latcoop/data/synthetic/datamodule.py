"""The synthetic world as a Lightning data module (registry: ``data/synthetic``).

``prepare_data`` fills the scene cache (generating only missing or invalid scenes); ``setup`` loads
the split(s) into memory (bit-packed grids). The train loader uses ``train_channel``, which the
LatencyCurriculum callback replaces epoch by epoch; val/test/predict use the channel as configured
(``channel=...`` on the command line sets the test-time latency). Predict uses the test split.
Every split uses the configured pose-error model (``pose_error=...``, injected like the channel).
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any, Optional

import lightning as L
from torch.utils.data import DataLoader

from latcoop.data.channel.base import Channel
from latcoop.data.collate import collate
from latcoop.data.groundtruth import check_rule
from latcoop.data.pose_error.base import PoseError
from latcoop.data.progress import progress
from latcoop.data.resumable import ResumableDataLoader
from latcoop.data.synthetic.dataset import EpochSampler, SyntheticCollabDataset
from latcoop.data.world.cache import cache_root, ensure_scene
from latcoop.data.world.config import WorldConfig, _plain, world_config
from latcoop.data.world.traffic import FRAME_DT
from latcoop.errors import ConfigError
from latcoop.registry import register
from latcoop.types import MAX_TAU

SPLITS = ("train", "val", "test")


def split_plan(scenes: Any, seeds: Any) -> dict[str, tuple[int, int]]:
    """{split: (seed, scene count)}; splits must use different seeds so they hold different scenes."""
    scenes, seeds = dict(_plain(scenes) or {}), dict(_plain(seeds) or {})
    missing = [s for s in SPLITS if s not in scenes or s not in seeds]
    if missing:
        raise ConfigError(f"data.scenes and data.seeds need an entry for each of {', '.join(SPLITS)}; missing: {', '.join(missing)}.")
    if len({int(seeds[s]) for s in SPLITS}) < len(SPLITS):
        raise ConfigError(f"data.seeds must differ between splits so train/val/test are different scenes; got {seeds}.")
    for s in SPLITS:
        if int(scenes[s]) < 1:
            raise ConfigError(f"data.scenes.{s}={scenes[s]}: each split needs at least one scene.")
    return {s: (int(seeds[s]), int(scenes[s])) for s in SPLITS}


def check_frame_s(frame_s: float, data_frame_s: float, data: str) -> float:
    """``frame_s`` (the root config's latency.frame_s) if it is the data's frame period, else a
    one-line ConfigError: the data's frames are where they are, a config cannot respace them."""
    try:
        ok = math.isclose(float(frame_s), data_frame_s, rel_tol=1e-9)
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ConfigError(
            f"latency.frame_s={frame_s!r}: {data} has one frame every {data_frame_s} s and no other; "
            f"drop the override (or set latency.frame_s={data_frame_s})."
        )
    return float(frame_s)


@register("data", "synthetic")
class SyntheticDataModule(L.LightningDataModule):
    """Collaborative batches (``CollabBatch``) from the embedded synthetic V2X world."""

    def __init__(
        self,
        channel: Channel,
        grid: dict,
        history: int = 3,
        max_tau: int = MAX_TAU,
        batch_size: int = 4,
        num_workers: int = 0,
        cache_dir: Optional[str] = None,
        gt_rule: str = "visible",
        frames: int = 40,
        scenes: Optional[dict] = None,
        seeds: Optional[dict] = None,
        town: Optional[dict] = None,
        traffic: Optional[dict] = None,
        agents: Optional[dict] = None,
        lidar: Optional[dict] = None,
        shuffle_seed: int = 0,
        supervision: str = "current",
        pose_error: Optional[PoseError] = None,
        motion_flow: bool = False,
        frame_s: float = FRAME_DT,
    ) -> None:
        super().__init__()
        self.frame_s = check_frame_s(frame_s, FRAME_DT, "the synthetic world")  # its physics runs at FRAME_DT
        self.motion_flow = bool(motion_flow)  # batches carry the world's motion (latcoop.data.motion.motion_flow)
        self.supervision = supervision
        self.pose_error = pose_error  # None: exact poses
        self.world: WorldConfig = world_config(frames=frames, town=town, traffic=traffic, agents=agents, lidar=lidar, grid=grid)
        self.plan = split_plan(scenes or {"train": 8, "val": 2, "test": 2}, seeds or {"train": 0, "val": 1, "test": 2})
        self.history, self.batch_size, self.num_workers = int(history), int(batch_size), int(num_workers)
        self.max_tau = int(max_tau)
        self.gt_rule = check_rule(gt_rule)
        self.cache_dir, self.shuffle_seed = cache_dir, int(shuffle_seed)
        if self.batch_size < 1 or self.num_workers < 0 or self.history < 1:
            raise ConfigError(
                f"data.batch_size={batch_size} and data.history={history} must be >= 1 and data.num_workers={num_workers} >= 0."
            )
        self.channel = channel  # val / test / predict
        self._train_channel = copy.deepcopy(channel)  # the curriculum may replace this one
        self.datasets: dict[str, SyntheticCollabDataset] = {}

    # -- facts other components may want ----------------------------------------------------
    @property
    def num_agents(self) -> int:
        return self.world.agents.count

    @property
    def neighbours(self) -> int:
        """J, the neighbour slots per ego."""
        return self.world.agents.count - 1

    @property
    def reach(self) -> int:
        """The largest latency the sample sets support (samples with t < reach + k - 1 are excluded)."""
        return max(self.max_tau, self.channel.max_tau, self._train_channel.max_tau)

    @property
    def train_channel(self) -> Channel:
        return self._train_channel

    @train_channel.setter
    def train_channel(self, channel: Channel) -> None:
        """Swap the training channel (the curriculum does this at epoch starts, before workers start)."""
        if channel.max_tau > self.reach:
            raise ConfigError(
                f"Training channel {channel!r} reaches tau={channel.max_tau} but the samples support up to "
                f"{self.reach} frames. Raise data.max_tau to at least {channel.max_tau}."
            )
        self._train_channel = channel
        if "train" in self.datasets:
            self.datasets["train"].channel = channel

    # -- Lightning hooks --------------------------------------------------------------------
    def prepare_data(self) -> list[Path]:
        """Generate every missing or invalid scene of every split; returns all scene files."""
        root = cache_root(self.cache_dir)
        jobs = [(split, seed, i) for split, (seed, count) in self.plan.items() for i in range(count)]
        paths = []
        for split, seed, i in progress(jobs, f"scenes world-{self.world.key()}"):
            path, _, _ = ensure_scene(self.world, root, split, seed, i, load=False)
            paths.append(path)
        return paths

    def load_split(self, split: str) -> list[dict]:
        seed, count = self.plan[split]
        root = cache_root(self.cache_dir)
        return [ensure_scene(self.world, root, split, seed, i)[1] for i in range(count)]

    def setup(self, stage: Optional[str] = None) -> None:
        wanted = {"fit": ("train", "val"), "validate": ("val",), "test": ("test",), "predict": ("test",)}
        for split in wanted.get(stage, SPLITS):
            if split not in self.datasets:
                channel = self._train_channel if split == "train" else self.channel
                self.datasets[split] = SyntheticCollabDataset(
                    self.load_split(split), self.world, split, self.history, self.reach, channel, self.gt_rule,
                    self.supervision, self.pose_error, self.motion_flow,
                )

    def _dataset(self, split: str) -> SyntheticCollabDataset:
        if split not in self.datasets:
            self.setup({"train": "fit", "val": "validate"}.get(split, "test"))
        return self.datasets[split]

    def _loader(self, split: str, sampler=None) -> DataLoader:
        # the train loader's position inside an epoch travels in checkpoints (exact mid-epoch resume)
        kind = ResumableDataLoader if split == "train" else DataLoader
        return kind(
            self._dataset(split),
            batch_size=self.batch_size,
            sampler=sampler,
            shuffle=False,
            num_workers=self.num_workers,
            collate_fn=collate,
            persistent_workers=False,  # workers re-fork each epoch and so see the curriculum's channel
        )

    def train_dataloader(self) -> DataLoader:
        data = self._dataset("train")
        return self._loader("train", EpochSampler(len(data), shuffle=True, seed=self.shuffle_seed))

    def val_dataloader(self) -> DataLoader:
        return self._loader("val")

    def test_dataloader(self) -> DataLoader:
        return self._loader("test")

    def predict_dataloader(self) -> DataLoader:
        return self._loader("test")
