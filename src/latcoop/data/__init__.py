"""Data: the synthetic world, the V2X-Sim reader, datasets and data modules.

It owns the world (``world``: town, traffic, LiDAR, the scene cache), the synthetic and V2X-Sim
datasets and data modules, collation, ground truth and the tracks' motion targets (``motion``).
The latency each sample carries is drawn by ``latcoop.latency.frames``'s channels. It may import
``latency``, ``geometry`` and ``core``.
"""
