"""latcoop: latency-aware collaborative perception."""

from latcoop.plugins import load_entry_points
from latcoop.registry import REGISTRY

__version__ = "0.1.0"

# The registry reads the plugins' entry points before its first look-up. The loader is injected
# here, where the package starts, so that latcoop.registry and latcoop.plugins import only one way.
REGISTRY.add_loader(load_entry_points)
