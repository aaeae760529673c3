"""latcoop: latency-aware collaborative perception."""

import os

# oneDNN (torch's CPU convolutions) keeps 1024 compiled kernels by default. A compensator's roll-out
# convolves a different number of links at every step, so one stage-2 step with batches of 8 asks
# for more kernel shapes than that and recompiles them again and again (docs/scaling.md). Read when
# the first kernel is made, so setting it here works even after torch was imported; a user's own
# setting wins.
os.environ.setdefault("ONEDNN_PRIMITIVE_CACHE_CAPACITY", "8192")

from latcoop.core.plugins import load_entry_points
from latcoop.core.registry import REGISTRY, register

__version__ = "0.1.0"
__all__ = ["REGISTRY", "__version__", "register"]

# The registry reads the plugins' entry points before its first look-up. The loader is injected
# here, where the package starts, so that latcoop.core.registry and latcoop.core.plugins import only one way.
REGISTRY.add_loader(load_entry_points)
