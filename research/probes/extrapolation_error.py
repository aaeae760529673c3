"""How far the traffic's own choices take it from where its history points: the position error of
kinematic extrapolation (latcoop.data.world.extrapolate, what ``data.supervision=extrapolated``
renders) against where each moving car really is, per latency.

    python research/probes/extrapolation_error.py [--split val] [overrides...]

Every car of every scene of the split, every frame t with k received frames before t - tau; a car
counts when it moved at least ``latcoop.data.motion.MIN_MOVE`` between t - tau and t (the cells the
skill metric calls moving). Perfect tracking is assumed: the error is the motion model's alone.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from hydra import compose, initialize_config_dir

from latcoop.data.motion import MIN_MOVE
from latcoop.data.world.extrapolate import extrapolate_boxes
from latcoop.run.build import build_datamodule

CONF = Path(__file__).resolve().parents[1] / "conf"
TAUS = (1, 3, 5, 7, 10)


def errors(scenes: list[dict[str, np.ndarray]], k: int, tau: int) -> tuple[np.ndarray, np.ndarray]:
    """(extrapolation error, true displacement) in metres of every moving car at latency ``tau``."""
    error, moved = [], []
    for scene in scenes:
        boxes = scene["car_boxes"].astype(np.float64)
        for t in range(k - 1 + tau, len(boxes)):
            newest = t - tau
            shift = np.linalg.norm(boxes[t, :, :2] - boxes[newest, :, :2], axis=1)
            keep = shift >= MIN_MOVE
            guess = extrapolate_boxes(boxes[newest - k + 1 : newest + 1], tau)
            error.append(np.linalg.norm(guess[keep, :2] - boxes[t, keep, :2], axis=1))
            moved.append(shift[keep])
    return np.concatenate(error), np.concatenate(moved)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--split", default="val", choices=("train", "val", "test"))
    parser.add_argument("overrides", nargs="*", help="config overrides (default: data=default)")
    args = parser.parse_args()
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        cfg = compose("config", overrides=["data=default", *args.overrides])
    datamodule = build_datamodule(cfg)
    datamodule.setup("fit" if args.split != "test" else "test")
    scenes = datamodule.datasets[args.split].scenes
    k = int(cfg.data.history)
    print(f"{args.split}: {len(scenes)} scenes, k = {k} received frames, cars that moved >= {MIN_MOVE} m")
    print("tau | car-frames | moved (median m) | error median | 75th pct | RMS | share within 1 m")
    for tau in TAUS:
        error, moved = errors(scenes, k, tau)
        print(f"{tau:3d} | {len(error):5d} | {np.median(moved):6.2f} | {np.median(error):6.2f} | "
              f"{np.percentile(error, 75):6.2f} | {np.sqrt((error ** 2).mean()):6.2f} | {(error < 1).mean():.2f}")


if __name__ == "__main__":
    main()
