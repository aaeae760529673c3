"""Data: the synthetic world, the latency channel, datasets and data modules."""
