"""latcoop: latency-aware collaborative perception."""

__version__ = "0.1.0"
