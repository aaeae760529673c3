"""Research oracles: evaluation-only stand-ins for a perfect compensator (see callback.py)."""

from oracles.callback import Oracle
from oracles.pipeline import MOTION_ORACLES, OraclePipeline, oracle_mode

__all__ = ["MOTION_ORACLES", "Oracle", "OraclePipeline", "oracle_mode"]
