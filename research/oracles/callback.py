"""``Oracle``: a Lightning callback that evaluates a trained detector with an oracle's maps.

It swaps the detector's pipeline for ``OraclePipeline`` when a validation, test or prediction
starts; the product's pipeline and data module know nothing of oracles. From the repository root:

    PYTHONPATH=research latcoop test ckpt_path=<disconet>/checkpoints/last.ckpt \
        +callbacks.oracle._target_=oracles.Oracle +callbacks.oracle.mode=flow \
        +data.motion_flow=true channel=fixed channel.tau=5 tag=oracle_flow
"""

from __future__ import annotations

from typing import Any, Union

import lightning as L

from latcoop.core.errors import ConfigError
from latcoop.model.pipelines.intermediate import IntermediatePipeline
from oracles.pipeline import OraclePipeline, oracle_mode


class Oracle(L.Callback):
    """Evaluate with the neighbours' maps replaced by an oracle's (``mode``: see ``oracles.pipeline``)."""

    def __init__(self, mode: Union[bool, str, float]) -> None:
        self.mode = oracle_mode(mode)

    def _swap(self, pl_module: Any) -> None:
        pipeline = pl_module.pipeline
        if isinstance(pipeline, OraclePipeline):
            return
        if type(pipeline) is not IntermediatePipeline:
            raise ConfigError(f"the oracle replaces intermediate fusion's neighbour maps; this detector fuses at the '{pipeline.stage}' stage.")
        pl_module.pipeline = OraclePipeline(pipeline, self.mode)

    def on_fit_start(self, trainer: L.Trainer, pl_module: Any) -> None:
        raise ConfigError("the oracle is for evaluation only (latcoop validate, test or predict), not for latcoop fit.")

    def on_validation_start(self, trainer: L.Trainer, pl_module: Any) -> None:
        self._swap(pl_module)

    def on_test_start(self, trainer: L.Trainer, pl_module: Any) -> None:
        self._swap(pl_module)

    def on_predict_start(self, trainer: L.Trainer, pl_module: Any) -> None:
        self._swap(pl_module)
