"""The benchmarks: presets of trainings and sweeps run as ``latcoop`` commands.

It owns the presets (``presets``), turning a preset into steps and writing its pages
(``benchmark``, ``bandwidth``, ``objects``), running the steps side by side (``runner``), the world
statistics (``world_stats``) and the compensators' cost table (``compensator_cost``). Run as
``python -m latcoop.bench.benchmark --preset <name>``. It may import every layer but ``cli``.
"""
