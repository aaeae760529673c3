"""The latency curriculum drives the training channel epoch by epoch, also inside workers."""

from __future__ import annotations

import lightning as L
import pytest
import torch
from omegaconf import OmegaConf

from latcoop.core.errors import ConfigError
from latcoop.core.presets import preset as load_preset
from latcoop.data.synthetic.datamodule import SyntheticDataModule
from latcoop.latency.channel import ExponentialChannel, FixedChannel, IdealChannel
from latcoop.latency.curriculum import LatencyCurriculum


def tiny_args() -> dict:
    args = OmegaConf.to_container(load_preset("data", "tiny"), resolve=True)
    args.pop("name")
    return args


class Recorder(L.LightningModule):
    """Records the latencies it is trained on; learns nothing."""

    def __init__(self) -> None:
        super().__init__()
        self.weight = torch.nn.Parameter(torch.zeros(1))
        self.seen: dict[int, list[int]] = {}

    def training_step(self, batch, batch_idx):
        self.seen.setdefault(self.current_epoch, []).extend(batch.tau[batch.neighbour_mask].tolist())
        return (self.weight * 0).sum()

    def configure_optimizers(self):
        return torch.optim.SGD(self.parameters(), lr=0.1)

    def transfer_batch_to_device(self, batch, device, dataloader_idx):
        return batch.to(device)


def test_schedule():
    cur = LatencyCurriculum(start=1, stop=3, every_n_epochs=2, then_mean=5.0, then_max=10)
    base = IdealChannel(drop=0.1, seed=7)
    taus = [cur.channel_for_epoch(e, base) for e in range(8)]
    assert [c.tau for c in taus[:6]] == [1, 1, 2, 2, 3, 3]
    assert all(isinstance(c, ExponentialChannel) and c.mean == 5.0 and c.max_tau == 10 for c in taus[6:])
    assert all(c.drop == 0.1 and c.seed == 7 for c in taus)


def test_trainer_sees_each_stage_in_worker_processes():
    dm = SyntheticDataModule(channel=IdealChannel(), **{**tiny_args(), "num_workers": 1, "batch_size": 8})
    model = Recorder()
    trainer = L.Trainer(
        max_epochs=4,
        limit_train_batches=2,
        limit_val_batches=0,
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        callbacks=[LatencyCurriculum(start=1, stop=3, every_n_epochs=1, then_mean=2.0, then_max=5)],
    )
    trainer.fit(model, datamodule=dm)
    assert [sorted(set(model.seen[e])) for e in range(3)] == [[1], [2], [3]]
    assert max(model.seen[3]) <= 5 and len(set(model.seen[3])) > 1
    assert isinstance(dm.train_channel, ExponentialChannel)
    assert dm.channel.max_tau == 0  # val/test keep the configured channel


def test_curriculum_beyond_the_data_reach_is_a_config_error():
    dm = SyntheticDataModule(channel=FixedChannel(tau=1), **tiny_args())  # max_tau 5
    trainer = L.Trainer(max_epochs=1, limit_train_batches=1, limit_val_batches=0, logger=False,
                        enable_checkpointing=False, enable_progress_bar=False, enable_model_summary=False,
                        callbacks=[LatencyCurriculum(start=1, stop=8)])
    with pytest.raises(ConfigError, match="data.max_tau=10"):
        trainer.fit(Recorder(), datamodule=dm)
