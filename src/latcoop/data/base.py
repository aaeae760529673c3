"""What every latcoop data module shares: the channels, the latency reach, the loaders and resumable
sampling. A data source subclasses ``CollabDataModule`` and says only where its samples come from:
``prepare_data`` (fill its cache), ``make_dataset(split, channel)``, and how many agents it has.

The train split uses ``train_channel``, which the LatencyCurriculum callback replaces epoch by
epoch; val / test / predict use the channel as configured (``channel=...`` on the command line sets
the test-time latency). Predict uses the test split.
"""

from __future__ import annotations

import copy
import math
from typing import Optional

import lightning as L
from torch.utils.data import DataLoader, Dataset

from latcoop.core.errors import ConfigError
from latcoop.data.collate import collate
from latcoop.data.resumable import EpochSampler, ResumableDataLoader
from latcoop.latency.channel.base import Channel
from latcoop.latency.frames import FRAME_S, MAX_TAU
from latcoop.latency.pose_error.base import PoseError

SPLITS = ("train", "val", "test")
# the splits each Lightning stage reads
STAGE_SPLITS = {"fit": ("train", "val"), "validate": ("val",), "test": ("test",), "predict": ("test",)}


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


class CollabDataModule(L.LightningDataModule):
    """Collaborative batches (``CollabBatch``) from one data source; subclasses make the datasets."""

    #: the data source in messages ("the synthetic world", "V2X-Sim 2.0")
    source = "the data"
    #: seconds between the source's frames (both built-in sources run at V2X-Sim's 5 Hz)
    data_frame_s = FRAME_S
    #: how a list of samples becomes a ``CollabBatch``
    collate_fn = staticmethod(collate)

    def __init__(
        self,
        channel: Channel,
        history: int = 3,
        max_tau: int = MAX_TAU,
        batch_size: int = 4,
        num_workers: int = 0,
        cache_dir: Optional[str] = None,
        shuffle_seed: int = 0,
        pose_error: Optional[PoseError] = None,
        frame_s: float = FRAME_S,
    ) -> None:
        super().__init__()
        self.frame_s = check_frame_s(frame_s, self.data_frame_s, self.source)
        self.history, self.batch_size, self.num_workers = int(history), int(batch_size), int(num_workers)
        if self.batch_size < 1 or self.num_workers < 0 or self.history < 1:
            raise ConfigError(
                f"data.batch_size={batch_size} and data.history={history} must be >= 1 and data.num_workers={num_workers} >= 0."
            )
        self.max_tau, self.cache_dir, self.shuffle_seed = int(max_tau), cache_dir, int(shuffle_seed)
        self.pose_error = pose_error  # None: exact poses
        self.channel = channel  # val / test / predict
        self._train_channel = copy.deepcopy(channel)  # the curriculum may replace this one
        self.datasets: dict[str, Dataset] = {}

    # -- what a data source says ------------------------------------------------------------
    @property
    def num_agents(self) -> int:
        raise NotImplementedError

    @property
    def range_m(self) -> float:
        """Half the side of the ego's BEV grid square, in metres."""
        raise NotImplementedError

    def make_dataset(self, split: str, channel: Channel) -> Dataset:
        """The samples of one split, drawing latency from ``channel``."""
        raise NotImplementedError

    # -- facts other components may want ----------------------------------------------------
    @property
    def neighbours(self) -> int:
        """J, the neighbour slots per ego."""
        return self.num_agents - 1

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
    def setup(self, stage: Optional[str] = None) -> None:
        for split in STAGE_SPLITS.get(stage, SPLITS):
            if split not in self.datasets:
                self.datasets[split] = self.make_dataset(split, self._train_channel if split == "train" else self.channel)

    def _dataset(self, split: str) -> Dataset:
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
            collate_fn=self.collate_fn,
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
