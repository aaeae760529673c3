"""Random collaborative batches of the right shapes: wiring and speed checks without a world."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch
from torch.utils.data import Dataset

from latcoop.core.errors import ConfigError
from latcoop.core.records import CollabBatch
from latcoop.core.registry import register
from latcoop.data.base import CollabDataModule
from latcoop.data.resumable import sample_key


class RandomCollabDataset(Dataset):
    """Deterministic random samples: sparse occupancy, random poses, random boxes."""

    def __init__(self, size: int, grid: dict, agents: int, history: int, max_boxes: int, seed: int, channel: Any) -> None:
        self.size, self.agents, self.history, self.max_boxes, self.seed = size, agents, history, max_boxes, seed
        self.channel = channel
        self.cells = int(round(2 * grid["range"] / grid["cell"]))
        self.z, self.range = grid["z_cells"], grid["range"]

    def __len__(self) -> int:
        return self.size

    def __getitem__(self, key: int | tuple[int, int]) -> dict[str, torch.Tensor]:
        epoch, index = sample_key(key)  # a new epoch draws new samples
        rng = np.random.default_rng([self.seed, index] + ([epoch] if epoch else []))
        j, k = self.agents - 1, self.history
        tau, delivered = self.channel.sample(rng, j)
        grids = (rng.random((1 + j * (k + 1), self.z, self.cells, self.cells)) < 0.02).astype(np.float32)
        n_boxes = int(rng.integers(1, self.max_boxes + 1))
        centres = rng.uniform(-0.8 * self.range, 0.8 * self.range, (n_boxes, 2))
        sizes = np.stack([rng.uniform(3.8, 5.2, n_boxes), rng.uniform(1.7, 2.1, n_boxes)], axis=1)
        yaws = rng.uniform(-math.pi, math.pi, (n_boxes, 1))
        boxes = np.zeros((self.max_boxes, 5), np.float32)
        boxes[:n_boxes] = np.concatenate([centres, sizes, yaws], axis=1)
        poses = np.concatenate([rng.uniform(-10, 10, (j, k + 1, 2)), rng.uniform(-math.pi, math.pi, (j, k + 1, 1))], axis=2)
        grids = torch.from_numpy(grids)
        return {
            "ego_bev": grids[0],
            "history_bev": grids[1 : 1 + j * k].view(j, k, *grids.shape[1:]),
            "current_bev": grids[1 + j * k :],
            "history_pose": torch.from_numpy(poses[:, :k].astype(np.float32)),
            "current_pose": torch.from_numpy(poses[:, k].astype(np.float32)),
            "tau": torch.as_tensor(tau, dtype=torch.long),
            "neighbour_mask": torch.as_tensor(delivered, dtype=torch.bool),
            "gt_boxes": torch.from_numpy(boxes),
            "gt_mask": torch.arange(self.max_boxes) < n_boxes,
            "index": torch.tensor(index),
        }


def collate_random(samples: list[dict[str, torch.Tensor]]) -> CollabBatch:
    stacked = {key: torch.stack([s[key] for s in samples]) for key in samples[0]}
    index = stacked.pop("index")  # the sample's index in the dataset, as the synthetic world's meta
    return CollabBatch(**stacked, meta={"index": index})


@register("data", "random")
class RandomDataModule(CollabDataModule):
    """Random batches with the CollabBatch contract (no learning signal: for wiring tests only)."""

    source = "the random data"
    collate_fn = staticmethod(collate_random)
    SPLIT_SEEDS = {"train": 0, "val": 1000, "test": 2000}  # offsets from seed: each split its own samples

    def __init__(
        self,
        channel: Any,
        grid: dict,
        history: int = 3,
        agents: int = 3,
        max_boxes: int = 4,
        batch_size: int = 2,
        samples: int = 8,
        num_workers: int = 0,
        seed: int = 0,
    ) -> None:
        for key, value, least in (("history", history, 1), ("agents", agents, 2), ("max_boxes", max_boxes, 1),
                                  ("batch_size", batch_size, 1), ("samples", samples, 1), ("num_workers", num_workers, 0)):
            if not isinstance(value, int) or isinstance(value, bool) or value < least:
                raise ConfigError(f"data.{key}={value!r}: it must be an integer >= {least}.")
        super().__init__(channel, history, channel.max_tau, batch_size, num_workers, shuffle_seed=seed)
        self.grid, self.agents, self.max_boxes, self.samples, self.seed = dict(grid), agents, max_boxes, samples, seed

    @property
    def num_agents(self) -> int:
        return self.agents

    @property
    def range_m(self) -> float:
        return float(self.grid["range"])

    def make_dataset(self, split: str, channel: Any) -> RandomCollabDataset:
        seed = self.seed + self.SPLIT_SEEDS[split]
        return RandomCollabDataset(self.samples, self.grid, self.agents, self.history, self.max_boxes, seed, channel)
