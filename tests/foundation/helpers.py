"""Shared test helpers (importable from every test folder: tests/conftest.py puts this folder on the
path): composing configs the way the CLI does, a seconds-long tiny fit, and an independent shapely
oracle for boxes."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path
from types import ModuleType

import shapely
from omegaconf import DictConfig

from latcoop.run.compose import compose_config as latcoop_compose

# A fit of seconds on the tiny world: two training batches, one validation batch, no logger or test.
TINY_FIT = ["data=tiny", "logger=none", "trainer.max_epochs=1", "trainer.limit_train_batches=2",
            "trainer.limit_val_batches=1", "test_after_fit=false"]


def benchmark_script(name: str) -> ModuleType:
    """``research/probes/<name>.py`` imported as a module (the scripts are not a package)."""
    path = Path(__file__).resolve().parents[2] / "research" / "probes" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def compose_config(overrides: list[str], output_dir: Path) -> DictConfig:
    """The composed run config with ``output_dir`` as its run folder, so ${hydra:...} resolves."""
    return latcoop_compose(overrides, run_dir=output_dir)


def box_polygon(box) -> shapely.Polygon:
    """The footprint of a BEV box ``(x, y, length, width, yaw, ...)`` (extra values, e.g. a height,
    are ignored; a tensor, array or list row) as a shapely polygon, built here without latcoop code
    so that it can be the oracle of latcoop's own geometry. Corners counter-clockwise from the
    front left: (+l/2, +w/2), (-l/2, +w/2), (-l/2, -w/2), (+l/2, -w/2), rotated by yaw about (x, y)."""
    x, y, length, width, yaw = (float(v) for v in list(box)[:5])
    c, s = math.cos(yaw), math.sin(yaw)
    corners = []
    for u, v in ((0.5, 0.5), (-0.5, 0.5), (-0.5, -0.5), (0.5, -0.5)):
        lx, ly = u * length, v * width
        corners.append((x + c * lx - s * ly, y + s * lx + c * ly))
    return shapely.Polygon(corners)
