"""The paper's latency curriculum: a fixed tau raised step by step over epochs, then random tau.

Epoch e < (stop - start + 1) * every_n_epochs trains with ``fixed(tau = start + e // every_n_epochs)``;
later epochs with ``exponential(mean=then_mean, max_tau=then_max)``. The callback drives the data
module's ``train_channel`` (SyntheticDataModule or any data module with a settable
``train_channel`` and a ``reach`` property); drop probability and seed are kept from the configured
channel. The channel is swapped at ``on_fit_start`` (epoch 0: before Lightning creates the first
training iterator) and at every ``on_train_epoch_start`` (before that epoch's iterator, and its
workers, are created), so workers always see the current stage.
"""

from __future__ import annotations

import lightning as L

from latcoop.core.errors import ConfigError
from latcoop.latency.channel.base import Channel
from latcoop.latency.channel.exponential import ExponentialChannel
from latcoop.latency.channel.fixed import FixedChannel
from latcoop.latency.frames import MAX_TAU


class LatencyCurriculum(L.Callback):
    """Raise a fixed training latency from ``start`` to ``stop`` frames, one step every
    ``every_n_epochs`` epochs, then switch to exponential sampling (mean ``then_mean``, clipped to ``then_max``)."""

    def __init__(self, start: int = 1, stop: int = MAX_TAU, every_n_epochs: int = 3, then_mean: float = 5.0, then_max: int = MAX_TAU) -> None:
        super().__init__()
        if not (0 <= start <= stop) or every_n_epochs < 1 or then_mean <= 0 or then_max < 0:
            raise ConfigError(
                f"LatencyCurriculum needs 0 <= start <= stop, every_n_epochs >= 1, then_mean > 0 and then_max >= 0; "
                f"got start={start}, stop={stop}, every_n_epochs={every_n_epochs}, then_mean={then_mean}, then_max={then_max}."
            )
        self.start, self.stop, self.every = int(start), int(stop), int(every_n_epochs)
        self.then_mean, self.then_max = float(then_mean), int(then_max)
        self._base: Channel | None = None

    @property
    def fixed_epochs(self) -> int:
        """Epochs spent on fixed latencies before random sampling starts."""
        return (self.stop - self.start + 1) * self.every

    def channel_for_epoch(self, epoch: int, base: Channel) -> Channel:
        """The training channel of ``epoch`` (drop and seed taken from ``base``)."""
        if epoch < self.fixed_epochs:
            return FixedChannel(tau=self.start + epoch // self.every, drop=base.drop, seed=base.seed)
        return ExponentialChannel(mean=self.then_mean, max_tau=self.then_max, drop=base.drop, seed=base.seed)

    def _datamodule(self, trainer: L.Trainer):
        dm = getattr(trainer, "datamodule", None)
        if dm is None or not hasattr(dm, "train_channel"):
            raise ConfigError(
                "LatencyCurriculum drives the data module's train_channel, but this run's data module has none "
                "(use data=tiny/default/... of the synthetic world, or remove the latency_curriculum callback)."
            )
        return dm

    def on_fit_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        dm = self._datamodule(trainer)
        self._base = dm.train_channel
        needed = max(self.stop, self.then_max)
        reach = getattr(dm, "reach", needed)
        if needed > reach:
            raise ConfigError(
                f"LatencyCurriculum goes up to tau={needed} frames but the data supports latencies up to {reach}. "
                f"Set data.max_tau={needed} (or lower the curriculum's stop/then_max)."
            )
        dm.train_channel = self.channel_for_epoch(trainer.current_epoch, self._base)

    def on_train_epoch_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        dm = self._datamodule(trainer)
        if self._base is None:
            self._base = dm.train_channel
        dm.train_channel = self.channel_for_epoch(trainer.current_epoch, self._base)
