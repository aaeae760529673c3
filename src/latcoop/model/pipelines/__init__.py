"""One pipeline per fusion stage (the fuser's ``stage``), behind the interface of ``base.Pipeline``."""

from __future__ import annotations

from typing import Optional

from latcoop.core.contracts import Parts
from latcoop.core.errors import ConfigError
from latcoop.model.feature_cache import FeatureCache
from latcoop.model.pipelines.base import Pipeline
from latcoop.model.pipelines.early import EarlyPipeline
from latcoop.model.pipelines.intermediate import IntermediatePipeline
from latcoop.model.pipelines.late import LatePipeline

PIPELINES: dict[str, type[Pipeline]] = {p.stage: p for p in (IntermediatePipeline, EarlyPipeline, LatePipeline)}


def make_pipeline(
    parts: Parts, range_m: float, feature_cache: Optional[FeatureCache], bypass: bool = False
) -> Pipeline:
    """The pipeline of the fuser's stage (the contract check has made sure it is one of them)."""
    if bypass and getattr(parts.compensator, "passthrough", False):
        raise ConfigError(
            "model.bypass_compensator=true evaluates a checkpoint without its compensator, but this model's "
            "compensator passes the message on already (none): there is nothing to bypass."
        )
    return PIPELINES[parts.fuser.stage](parts, range_m, feature_cache, bypass)
