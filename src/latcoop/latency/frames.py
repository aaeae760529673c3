"""The latency block's two numbers for code that runs without a composed config.

The frame period and the largest latency are stated once, in the root config's ``latency`` block
(conf/config.yaml). A run reads them from its composed config; this module reads the same block
from the file once, so constructor defaults (channels, data modules, compensators, the curriculum)
and the synthetic world's physics use the one definition instead of repeating its numbers.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from omegaconf import OmegaConf


def _block() -> tuple[float, int]:
    latency = OmegaConf.load(Path(str(resources.files("latcoop.conf"))) / "config.yaml").latency
    return float(latency.frame_s), int(latency.max_tau)


#: seconds between frames (V2X-Sim's 5 Hz, which the synthetic world's physics copies)
#: and the default largest latency, in frames
FRAME_S, MAX_TAU = _block()
#: microseconds per frame: capture instants and arrivals are whole microseconds, exact for whole frames
FRAME_US = int(round(FRAME_S * 1e6))
