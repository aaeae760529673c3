"""Learning curves of compensator trainings: validation skill and AP against training steps.

Read from each run's ``metrics.csv`` (the CSV logger): one row per validation. The benchmark draws
them (``stage2_curve.png``) and tabulates them, so a reader sees whether the stage-2 budget has
flattened the curve. To compare any runs by hand (writes ``<out>/curves.md`` and ``<out>/stage2_curve.png``):

    python -m latcoop.reporting.learning_curve --out research/rounds/compensation_erase off=runs/a on=runs/b
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path
from typing import Any

from latcoop.core.files import atomic_write_text, save_figure

COLUMNS = ("val/skill_moving", "val/skill_static", "val/skill_all", "val/confidence", "val/confidence_moving",
           "val/confidence_static", "val/ap@0.5")


def read_curve(run: Path) -> list[dict[str, float]]:
    """The validation rows of ``<run>/metrics.csv`` (step, epoch and ``COLUMNS``); [] without one."""
    path = run / "metrics.csv"
    if not path.is_file():
        return []
    points = []
    with path.open(newline="") as f:
        for row in csv.DictReader(f):
            if not row.get("val/ap@0.5"):
                continue
            point = {"step": float(row["step"]), "epoch": float(row["epoch"])}
            point.update({key: float(row[key]) if row.get(key) else math.nan for key in COLUMNS})
            points.append(point)
    return points


def markdown(curves: dict[str, list[dict[str, float]]]) -> str:
    """One row per validation of every run: step, skill on moving / static / all cells, M on all /
    moving / static cells, AP@0.5."""
    lines = [
        "| run | step | skill (moving) | skill (static) | skill (all) | confidence M | M (moving) | M (static) | val AP@0.5 |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, points in curves.items():
        for p in points:
            cells = [f"{p[k]:.3f}" if not math.isnan(p[k]) else "" for k in COLUMNS[:-1]]
            lines.append(f"| {name} | {int(p['step'])} | {' | '.join(cells)} | {100 * p['val/ap@0.5']:.1f} |")
    return "\n".join(lines) + "\n"


def plot(curves: dict[str, list[dict[str, float]]], path: Path) -> Path:
    """Skill on moving and static cells, and validation AP@0.5, against training steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharex=True)
    for name, points in curves.items():
        steps = [p["step"] for p in points]
        (line,) = axes[0].plot(steps, [p["val/skill_moving"] for p in points], marker="o", label=f"{name} (moving)")
        axes[0].plot(steps, [p["val/skill_static"] for p in points], ls="--", color=line.get_color(), label=f"{name} (static)")
        axes[1].plot(steps, [100 * p["val/ap@0.5"] for p in points], marker="o", color=line.get_color(), label=name)
    axes[0].axhline(0.0, color="grey", lw=0.8)
    axes[0].set_title("validation skill (1 - MSE / MSE of the stale message)")
    axes[1].set_title("validation AP@0.5 (training latency model)")
    for ax in axes:
        ax.set_xlabel("training step (batches)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    return save_figure(fig, path)


def learning_curves(runs: dict[str, Path], out: Path) -> dict[str, Any]:
    """Read every run's curve, write ``<out>/stage2_curve.png``; returns the markdown and the figure."""
    curves = {name: points for name, run in runs.items() if (points := read_curve(run))}
    if not curves:
        return {"markdown": "", "plot": None}
    return {"markdown": markdown(curves), "plot": plot(curves, out / "stage2_curve.png")}


def main(argv: list[str] | None = None) -> int:
    """``NAME=RUN ...``: the runs' curves as ``<out>/curves.md`` (the table) and ``<out>/stage2_curve.png``."""
    parser = argparse.ArgumentParser(prog="python -m latcoop.reporting.learning_curve", description=main.__doc__)
    parser.add_argument("--out", type=Path, required=True, help="folder for curves.md and stage2_curve.png")
    parser.add_argument("runs", nargs="+", metavar="NAME=RUN", help="a name for the table and a run folder with metrics.csv")
    args = parser.parse_args(argv)
    runs = {}
    for item in args.runs:
        name, sep, folder = item.partition("=")
        if not sep or not name or not folder:
            parser.error(f"{item!r}: give each run as NAME=RUN_FOLDER, e.g. syncnet=runs/syncnet")
        if not (Path(folder) / "metrics.csv").is_file():
            parser.error(f"{folder}/metrics.csv does not exist: pass a run folder written with logger=csv")
        runs[name] = Path(folder)
    args.out.mkdir(parents=True, exist_ok=True)
    curves = learning_curves(runs, args.out)
    atomic_write_text(args.out / "curves.md", curves["markdown"])
    print(f"wrote {args.out / 'curves.md'} and {curves['plot']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
