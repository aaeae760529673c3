"""Data order under DDP and resume: latcoop's per-epoch train sampler, sharded the way Lightning does
it, and the resumable train loader's mid-epoch skip, against plain DataLoader/list oracles."""

from __future__ import annotations

import torch
from lightning.fabric.utilities.distributed import DistributedSamplerWrapper
from torch.utils.data import DataLoader

from latcoop.data.resumable import EpochSampler, ResumableDataLoader


def shards(size: int, world: int, epoch: int) -> list[list]:
    """What each rank's sampler yields when Lightning replaces the sampler for DDP (shuffle=False:
    Lightning does not reshuffle a custom sampler; EpochSampler shuffles itself)."""
    out = []
    for rank in range(world):
        wrapper = DistributedSamplerWrapper(EpochSampler(size, seed=3), num_replicas=world, rank=rank, shuffle=False)
        wrapper.set_epoch(epoch)
        out.append(list(wrapper))
    return out


def test_ranks_split_each_epoch_into_disjoint_shards_of_the_single_process_order():
    single = EpochSampler(10, seed=3)
    for epoch in (0, 1):
        single.set_epoch(epoch)
        order = list(single)
        r0, r1 = shards(10, 2, epoch)
        assert r0 == order[0::2] and r1 == order[1::2]
        assert sorted(r0 + r1) == sorted(order)
        assert all(key[0] == epoch for key in r0 + r1)  # the latency draws follow the epoch
    assert shards(10, 2, 0) != shards(10, 2, 1)  # a new order every epoch, the same on every rank


class Numbers(torch.utils.data.Dataset):
    def __len__(self) -> int:
        return 10

    def __getitem__(self, key):
        return key[1] if isinstance(key, tuple) else key


def batches(loader) -> list[list[int]]:
    return [b.tolist() for b in loader]


def test_resumable_loader_skips_the_batches_of_the_saved_epoch_only():
    sampler = EpochSampler(10, seed=5)
    plain = DataLoader(Numbers(), batch_size=3, sampler=sampler)
    sampler.set_epoch(2)
    expected = batches(plain)  # oracle: the uninterrupted epoch
    loader = ResumableDataLoader(Numbers(), batch_size=3, sampler=EpochSampler(10, seed=5))
    loader.sampler.set_epoch(2)
    it = iter(loader)
    seen = [next(it).tolist(), next(it).tolist()]
    state = loader.state_dict()
    assert state == {"epoch": 2, "batches": 2} and seen == expected[:2]

    resumed = ResumableDataLoader(Numbers(), batch_size=3, sampler=EpochSampler(10, seed=5))
    resumed.load_state_dict(state)
    resumed.sampler.set_epoch(2)  # Lightning sets the epoch after load_state_dict, before the first batch
    assert len(resumed) == len(expected)  # the length Lightning plans the epoch with is unchanged
    rest = batches(resumed)
    assert seen + rest == expected
    assert resumed.state_dict()["batches"] == len(expected)
    resumed.sampler.set_epoch(3)
    sampler.set_epoch(3)
    assert batches(resumed) == batches(plain)  # the next epoch is whole again


def test_state_saved_at_an_epoch_end_does_not_skip_the_next_epoch():
    loader = ResumableDataLoader(Numbers(), batch_size=4, sampler=EpochSampler(10, seed=1))
    loader.load_state_dict({"epoch": 0, "batches": 3})
    loader.sampler.set_epoch(1)  # the resumed run starts the following epoch
    assert sum(len(b) for b in batches(loader)) == 10
