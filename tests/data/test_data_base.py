"""The shared data-module base (latcoop.data.base): every source gets the same channels, reach,
loaders and resumable sampling; the random data is one such source."""

from __future__ import annotations

import pytest
import torch

from latcoop.core.errors import ConfigError
from latcoop.data.base import CollabDataModule
from latcoop.data.random import RandomDataModule
from latcoop.data.resumable import EpochSampler, ResumableDataLoader, sample_key
from latcoop.data.synthetic import SyntheticDataModule
from latcoop.data.v2xsim import V2XSimDataModule
from latcoop.latency.channel import FixedChannel, IdealChannel

GRID = {"range": 8.0, "cell": 1.0, "z_cells": 2}


def test_every_built_in_source_is_a_collab_data_module():
    assert all(issubclass(kind, CollabDataModule) for kind in (SyntheticDataModule, V2XSimDataModule, RandomDataModule))


def test_the_base_owns_loaders_sampling_and_the_training_channel():
    dm = RandomDataModule(FixedChannel(tau=2), GRID, agents=3, samples=6, batch_size=2)
    assert (dm.num_agents, dm.neighbours, dm.range_m, dm.reach) == (3, 2, 8.0, 2)
    train = dm.train_dataloader()
    assert isinstance(train, ResumableDataLoader) and isinstance(train.sampler, EpochSampler)
    assert [sample_key(k) for k in ((3, 5), [1, 2], 7, torch.tensor(4))] == [(3, 5), (1, 2), (0, 7), (0, 4)]
    first = next(iter(train))
    train.sampler.set_epoch(1)
    assert not torch.equal(next(iter(train)).ego_bev, first.ego_bev)  # a new epoch draws new samples
    assert torch.equal(next(iter(dm.val_dataloader())).ego_bev, next(iter(dm.val_dataloader())).ego_bev)
    assert not torch.equal(next(iter(dm.val_dataloader())).ego_bev, next(iter(dm.test_dataloader())).ego_bev)
    dm.train_channel = FixedChannel(tau=1)  # the curriculum's swap reaches the built dataset
    assert dm.datasets["train"].channel.tau == 1 and dm.channel.tau == 2
    with pytest.raises(ConfigError, match="reaches tau=5 but the samples support up to 2"):
        dm.train_channel = FixedChannel(tau=5)


def test_a_source_that_says_nothing_fails_by_name():
    class Bare(CollabDataModule):
        pass

    bare = Bare(IdealChannel())
    with pytest.raises(NotImplementedError):
        bare.setup("fit")
    with pytest.raises(ConfigError, match="data.batch_size=0"):
        Bare(IdealChannel(), batch_size=0)
