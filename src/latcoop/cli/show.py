"""`latcoop show`: pictures of saved predictions (``latcoop predict``), no model needed.

    latcoop show RUN [RUN ...] [frames=I,J,...] [scene=S] [worst=N] [out=DIR] [iou=0.5] [score_min=0.3] [gif=true] [features=true]

Each RUN is a predict run folder (or its predictions.pt). Every chosen ego frame becomes one PNG
with one panel per run, side by side (e.g. no latency, stale, compensated): the ego's grid, the
neighbours' received grids warped into the ego frame, ground truth, and detections coloured by the
AP matching at ``iou`` (true positive, false positive, missed). Frames: ``frames=`` by sample
index, ``scene=`` every ego frame of one test scene (the first ego), ``worst=N`` the N frames whose
AP@``iou`` falls most from the first run to the second; default: worst=4 for two runs or more,
else the 4 frames with the most ground truth. ``gif=true`` also animates the chosen frames (in
order) into one GIF. ``features=true`` also draws, per frame and late link, the feature maps of the
runs whose compensator learnt (``latcoop.reporting.pictures.features``). The grids are re-read from each
run's data (its config.yaml), never re-predicted.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import OmegaConf

from latcoop.core.errors import ConfigError, DataError
from latcoop.core.files import writable_folder
from latcoop.evaluation.metrics import average_precision, match_detections
from latcoop.model.predictions import Predictions, load_predictions
from latcoop.reporting.pictures.bev import Panel, draw_panel, legend, sample_grids
from latcoop.reporting.pictures.features import check_features, feature_figure

OPTIONS = {"frames": str, "scene": int, "worst": int, "out": str, "iou": float, "score_min": float, "gif": str, "features": str}


def parse(rest: list[str]) -> tuple[list[str], dict[str, Any]]:
    """(run paths, options) of the command line; one-line ConfigError for anything else."""
    runs, options = [], {}
    for arg in rest:
        if "=" not in arg:
            runs.append(arg)
            continue
        key, value = arg.split("=", 1)
        if key not in OPTIONS:
            raise ConfigError(f"latcoop show: unknown option {key!r}; it takes {', '.join(f'{k}=' for k in OPTIONS)} after the run folders.")
        try:
            options[key] = OPTIONS[key](value)
        except ValueError:
            raise ConfigError(f"latcoop show: {key}={value!r} must be a {OPTIONS[key].__name__}.") from None
    if not runs:
        raise ConfigError("latcoop show needs a predict run folder (or predictions.pt): latcoop show runs/predict/<date>_<time> [more runs] [frames=0,5].")
    for flag in ("gif", "features"):
        if options.get(flag, "false") not in ("true", "false"):
            raise ConfigError(f"latcoop show: {flag}={options[flag]!r} must be true or false.")
    if not 0.0 < options.get("iou", 0.5) <= 1.0:
        raise ConfigError(f"latcoop show: iou={options['iou']} must lie in (0, 1].")
    return runs, options


def frame_ap(record: dict[str, Any], iou: float) -> float:
    """AP@iou of one frame alone (the AP metric's matching and integration)."""
    n_gt = len(record["gt_boxes"])
    if n_gt == 0:
        return float("nan")
    boxes, scores = record["boxes"][None], record["scores"][None]
    _, valid, tp = match_detections(boxes, scores, torch.ones_like(scores, dtype=torch.bool), record["gt_boxes"][None],
                                    torch.ones(1, n_gt, dtype=torch.bool), torch.tensor([iou]))
    return float(average_precision(tp[0, valid[0], 0], n_gt))


def choose_frames(runs: list[Predictions], options: dict[str, Any]) -> list[int]:
    """The sample indices to draw."""
    first = runs[0]
    if "frames" in options:
        try:
            wanted = [int(v) for v in options["frames"].split(",") if v.strip()]
        except ValueError:
            raise ConfigError(f"latcoop show: frames={options['frames']!r} must be sample indices, e.g. frames=0,12.") from None
        for run in runs:
            for index in wanted:
                run.frame(index)  # a one-line DataError for an index the run does not hold
        return wanted
    if "scene" in options:
        scene = options["scene"]
        records = [r for r in first.frames if r.get("scene") == scene]
        if not records:
            scenes = sorted({r.get("scene") for r in first.frames if "scene" in r})
            raise DataError(f"latcoop show: scene={scene} is not in {first.path} (its scenes: {scenes or 'none recorded'}).")
        ego = min(r["ego"] for r in records)
        return [r["index"] for r in sorted(records, key=lambda r: r["t"]) if r["ego"] == ego]
    count = options.get("worst", 4)
    if count < 1:
        raise ConfigError(f"latcoop show: worst={count} must be >= 1.")
    if len(runs) == 1:
        if "worst" in options:
            raise ConfigError(f"latcoop show: worst={count} ranks frames by the AP lost from the first run to the second; pass two runs.")
        return [r["index"] for r in sorted(first.frames, key=lambda r: -len(r["gt_boxes"]))[:count]]
    iou = options.get("iou", 0.5)
    loss = [(frame_ap(r, iou) - frame_ap(runs[1].frame(r["index"]), iou), r["index"]) for r in first.frames]
    return [index for drop, index in sorted((d, i) for d, i in loss if np.isfinite(d))[::-1][:count]]


def run_config(run: Predictions) -> Any:
    """The config.yaml of a predict run's folder; one-line DataError when it is missing or unreadable."""
    config = run.path.parent / "config.yaml"
    if not config.is_file():
        raise DataError(f"{config} is missing: `latcoop show` re-reads the grids through the run's config; pass a predict run folder.")
    try:
        return OmegaConf.load(config)
    except Exception as err:  # malformed YAML, or a tag the safe loader refuses
        raise DataError(f"{config} cannot be read ({type(err).__name__}); it is not the config `latcoop predict` wrote.") from None


def check_one_world(runs: list[Predictions]) -> None:
    """Runs drawn side by side must show the same scenes: their worlds' fingerprints must agree."""
    from latcoop.core.fingerprint import world_fingerprint

    worlds = {run.path.parent: world_fingerprint(OmegaConf.to_container(run_config(run).data, resolve=True)) for run in runs}
    if len(set(worlds.values())) > 1:
        listed = ", ".join(f"{folder} ({world})" for folder, world in worlds.items())
        raise DataError(f"These predict runs come from different worlds, so their frames are different scenes: {listed}. "
                        "Show runs of one world together.")


class Grids:
    """The ego's and the neighbours' (warped) occupied cells of a run's samples, from its data."""

    def __init__(self, run: Predictions) -> None:
        from latcoop.run.build import build_datamodule

        self.datamodule = build_datamodule(run_config(run))
        self.datamodule.setup("predict")
        self.range_m = self.datamodule.range_m

    def __call__(self, record: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        sample = self.datamodule.datasets["test"][record["index"]]
        if not torch.equal(sample["tau"], record["tau"]):
            raise DataError(f"Sample {record['index']} now draws latencies {sample['tau'].tolist()}, the predictions "
                            f"{record['tau'].tolist()}: the data or channel changed since `latcoop predict`.")
        return sample_grids(sample, self.range_m)


def show_main(rest: list[str]) -> int:
    """Draw the chosen frames of the given runs; prints the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if any(a in ("-h", "--help") for a in rest):
        print(__doc__)
        return 0
    paths, options = parse(rest)
    runs = [load_predictions(p) for p in paths]
    out = writable_folder(options.get("out", Path(runs[0].path).parent / "pictures"), "out")  # before any drawing
    check_one_world(runs)
    learnt = [run for run in runs if "links" in run.frames[0]]
    if options.get("features") == "true" and not learnt:
        check_features(runs[0])
    frames = choose_frames(runs, options)
    grids = [Grids(run) for run in runs]
    iou, score_min = options.get("iou", 0.5), options.get("score_min", 0.3)
    figures = []
    for index in frames:
        fig, axes = plt.subplots(1, len(runs), figsize=(5.2 * len(runs), 6.0), squeeze=False)
        for ax, run, grid in zip(axes[0], runs, grids, strict=True):
            record = run.frame(index)
            ego, neighbours = grid(record)
            taus = record["tau"][record["delivered"]].tolist()
            title = f"{run.method}\n{run.channel}, tau per link {taus}"
            draw_panel(ax, Panel(title, ego, neighbours, record["boxes"], record["scores"], record["gt_boxes"]), grid.range_m, iou, score_min)
        where = runs[0].frame(index)
        fig.suptitle(f"sample {index} (scene {where.get('scene')}, t={where.get('t')}, ego {where.get('ego')}): "
                     f"detections scoring >= {score_min}, matched at IoU {iou}", fontsize=10)
        legend(fig)
        fig.tight_layout(rect=(0, 0.05, 1, 1))
        path = out / f"frame_{index:05d}.png"
        fig.savefig(path, dpi=100)
        figures.append(path)
        print(path)
        plt.close(fig)
        for run in learnt if options.get("features") == "true" else []:
            fig = feature_figure(run, run.frame(index))
            if fig is not None:  # a frame with no late link has nothing to compensate
                path = out / f"features_{index:05d}_run{runs.index(run)}.png"
                fig.savefig(path, dpi=100)
                print(path)
                plt.close(fig)
    if options.get("gif") == "true":
        print(animate(figures, out / "frames.gif"))
    return 0


def animate(pngs: list[Path], path: Path, fps: float = 2.0) -> Path:
    """The PNGs as one GIF (matplotlib's pillow writer), written atomically."""
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    from latcoop.core.files import atomic_write

    images = [plt.imread(p) for p in pngs]
    fig = plt.figure(figsize=(images[0].shape[1] / 100, images[0].shape[0] / 100), dpi=100)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.axis("off")
    shown = ax.imshow(images[0])
    animation = FuncAnimation(fig, lambda i: [shown.set_data(images[i])], frames=len(images))
    atomic_write(path, lambda tmp: animation.save(tmp, writer=PillowWriter(fps=fps)), suffix=".tmp.gif")
    plt.close(fig)
    return path
