"""Resumable sampling: a train DataLoader whose position inside an epoch travels in checkpoints (exact
mid-epoch resume), and the sampler whose keys carry the epoch.

Data modules return it from ``train_dataloader``; a third-party data module that wants exact
mid-epoch resume does the same (it takes DataLoader's arguments unchanged).
"""

from __future__ import annotations

from collections.abc import Iterator
from itertools import islice
from typing import Any, Optional

import numpy as np
from torch.utils.data import DataLoader, Sampler


class ResumableDataLoader(DataLoader):
    """A DataLoader whose position inside an epoch travels in checkpoints.

    Lightning saves ``state_dict()`` of every train loader that has one and calls ``load_state_dict``
    on resume; the first epoch after a mid-epoch resume then skips the batches the killed run already
    trained on, by index only (no sample is loaded), so the data order matches an uninterrupted run.
    Works with DDP: Lightning rebuilds this class around its distributed sampler, and each rank skips
    its own shard's batches. The skip applies only if the sampler resumes in the saved epoch.
    """

    _yielded = 0  # batches handed out by the current iterator (batch index + 1 at a save)
    _resume: Optional[dict] = None
    _skip = 0

    def state_dict(self) -> dict[str, Any]:
        return {"epoch": _sampler_epoch(self), "batches": int(self._yielded)}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self._resume = dict(state)

    @property
    def _index_sampler(self) -> Any:
        sampler = super()._index_sampler
        return _SkipFirst(sampler, self._skip) if self._skip else sampler

    def __iter__(self) -> Iterator[Any]:
        # A generator: its body runs at the first batch, after Lightning has set the sampler's epoch.
        resume, self._resume = self._resume, None
        skip = 0
        if resume and resume.get("epoch") is not None and resume.get("epoch") == _sampler_epoch(self):
            skip = int(resume.get("batches", 0))
        self._skip = skip
        try:
            iterator = super().__iter__()  # the index sampler is read (with the skip) right here
        finally:
            self._skip = 0
        self._yielded = skip
        for batch in iterator:
            self._yielded += 1
            yield batch


class _SkipFirst:
    """The first ``count`` batches of a batch sampler left out."""

    def __init__(self, sampler: Any, count: int) -> None:
        self.sampler, self.count = sampler, int(count)

    def __iter__(self) -> Iterator[Any]:
        return islice(iter(self.sampler), self.count, None)

    def __len__(self) -> int:
        return max(len(self.sampler) - self.count, 0)


def _sampler_epoch(loader: DataLoader) -> Optional[int]:
    epoch = getattr(loader.sampler, "epoch", None)
    return int(epoch) if epoch is not None else None


def sample_key(key: int | tuple[int, int] | list[int]) -> tuple[int, int]:
    """``(epoch, index)`` of a dataset key: the train sampler's ``(epoch, index)`` pairs, or a plain
    index (val / test, and any loader without an ``EpochSampler``) meaning epoch 0."""
    return (int(key[0]), int(key[1])) if isinstance(key, (tuple, list)) else (0, int(key))


class EpochSampler(Sampler):
    """Yields ``(epoch, index)`` keys, shuffled per epoch from ``seed``; Lightning calls ``set_epoch``."""

    def __init__(self, size: int, shuffle: bool = True, seed: int = 0) -> None:
        self.size, self.shuffle, self.seed, self.epoch = int(size), shuffle, int(seed), 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = int(epoch)

    def __iter__(self):
        order = np.random.default_rng([self.seed, self.epoch]).permutation(self.size) if self.shuffle else range(self.size)
        return iter([(self.epoch, int(i)) for i in order])

    def __len__(self) -> int:
        return self.size
