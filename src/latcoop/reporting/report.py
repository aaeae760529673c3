# Over 300 lines: one command's outputs (collecting runs, the markdown tables, the CSV and three
# plots) read the same rows; splitting them would scatter one row format over several files.
"""`latcoop report <folder>`: runs -> a markdown table, a CSV and a plot.

The plot is AP versus latency (``ap_vs_latency.png``), or, when every run was evaluated at the same
latency, AP per method as bars (``ap_by_method.png``). Runs of learnable compensators also carry the
feature-space skill (``latcoop.evaluation.skill``): the table shows it beside AP, and ``skill_vs_latency.png``
plots it against latency.

The table also gives the bytes per message of every run (``latcoop.latency.message_size``: what one
neighbour sends one ego per frame); a ``bandwidth`` channel's latency is its mean latency in frames
before rounding up and dropping (``latcoop.latency.channel.bandwidth.mean_latency_s``).

Every run folder holds a ``results.json`` (written by fit/test). The report refuses folders with no
runs, and runs whose evaluation protocols differ (AP thresholds, sort mode, range, ground-truth
rule, world), since their numbers cannot be compared.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any, Optional

from latcoop.core.errors import LatcoopError
from latcoop.core.files import atomic_write_text, save_figure, writable_folder
from latcoop.core.fingerprint import world_fingerprint

AP_KEYS = ("ap@0.3", "ap@0.5", "ap@0.7")
SKILL_KEYS = ("skill_moving", "skill_static", "confidence")
REGION_CONFIDENCE_KEYS = ("confidence_moving", "confidence_static")  # report.csv only
# Protocol parts that must agree for numbers to be comparable (the latency model may differ: it is the x axis).
SHARED_PROTOCOL = ("metric", "range_m", "gt_rule", "data", "history", "world")


def latency_of(channel: dict[str, Any], bytes_per_message: Optional[float] = None) -> float:
    """The latency a run was evaluated at, in frames (a random model gives its expected value; a
    ``bandwidth`` channel needs the run's bytes per message)."""
    name = channel.get("name", "")
    if name == "ideal":
        return 0.0
    if name == "bandwidth":
        return _bandwidth_latency(channel, bytes_per_message)
    for key in ("tau", "mean"):
        if key in channel:
            return float(channel[key])
    if "taus" in channel:
        taus = list(channel["taus"])
        return sum(taus) / max(len(taus), 1)
    if "low" in channel and "high" in channel:
        return (float(channel["low"]) + float(channel["high"])) / 2
    if "n" in channel and "p" in channel:
        return float(channel["n"]) * float(channel["p"])
    return float("nan")


def _bandwidth_latency(channel: dict[str, Any], bytes_per_message: Optional[float]) -> float:
    """Mean latency in frames of a bandwidth channel for messages of ``bytes_per_message`` bytes."""
    from latcoop.latency.channel.bandwidth import mean_latency_s
    from latcoop.latency.frames import FRAME_S

    keys = ("rate_mbit_s", "rate_sigma", "processing_ms", "jitter_ms")
    if bytes_per_message is None or bytes_per_message != bytes_per_message or any(k not in channel for k in keys):
        return float("nan")
    return mean_latency_s(bytes_per_message, *(float(channel[k]) for k in keys)) / FRAME_S


def _bytes_of(results: dict[str, Any], stage: str) -> float:
    """The run's bytes per message: from its protocol, else its test log, else NaN (older runs)."""
    value = results.get("protocol", {}).get("bytes_per_message")
    if value is None:
        value = results.get("metrics", {}).get(f"{stage}/bytes_per_message")
    return float("nan") if value is None else float(value)


def _world_of(config: Path) -> Optional[str]:
    """The fingerprint of the data section of a run's config.yaml (None without a readable one):
    the same world gets the same identity however old the results file that recorded it."""
    import yaml

    try:
        data = yaml.safe_load(config.read_text()).get("data")
    except (OSError, yaml.YAMLError, AttributeError):
        return None
    return world_fingerprint(data) if isinstance(data, dict) else None


def collect(folder: Path, mixed: bool = False) -> list[dict[str, Any]]:
    """One row per run under ``folder`` (recursively), checked for a common protocol (``mixed``:
    not checked; each row then names its world)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise LatcoopError(f"{folder} is not a folder; pass a runs or multirun folder, e.g. runs/multirun/test/<date>.")
    files = sorted(folder.rglob("results.json"))
    if not files:
        raise LatcoopError(f"No runs under {folder}: found no results.json (written by `latcoop fit` or `latcoop test`).")
    rows, reference = [], None
    counted: dict[str, tuple[Path, float]] = {}  # split -> (first run, its ego frames)
    for path in files:
        try:
            results = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as err:
            raise LatcoopError(f"{path} cannot be read as JSON ({err}); delete it or rerun that job.") from err
        if not isinstance(results, dict) or not isinstance(results.get("metrics"), dict) or not results["metrics"]:
            raise LatcoopError(
                f"{path} is not a latcoop results file (expected an object with 'metrics', 'protocol' and 'method', "
                "as `latcoop fit` / `latcoop test` write it); delete it or rerun that job."
            )
        protocol = results.get("protocol", {})
        shared = {k: protocol.get(k) for k in SHARED_PROTOCOL}
        if shared.get("world") is not None:  # today's fingerprint of the world the run's config names
            shared["world"] = _world_of(path.parent / "config.yaml") or shared["world"]
        if reference is None:
            reference = (path, shared)
        elif not mixed:
            for key in SHARED_PROTOCOL:
                if key == "world" and None in (shared[key], reference[1][key]):
                    continue  # results written before worlds were fingerprinted
                if shared[key] != reference[1][key]:
                    raise LatcoopError(
                        f"Runs with different protocols cannot share a report: '{key}' is {reference[1][key]!r} in "
                        f"{reference[0]} but {shared[key]!r} in {path}. Report them separately, or pass "
                        "mixed=true to put them in one table anyway (each row then names its world)."
                    )
        metrics = results.get("metrics", {})
        stage = "test" if any(k.startswith("test/") for k in metrics) else "val"
        frames = metrics.get(f"{stage}/frames")  # absent in results written before it was recorded
        if frames is not None and not mixed:
            first = counted.setdefault(stage, (path, frames))
            if first[1] != frames:
                raise LatcoopError(
                    f"Runs over different parts of the {stage} split cannot share a report: {first[0]} evaluated "
                    f"{first[1]:.0f} ego frames, {path} {frames:.0f} (a trainer.limit_{stage}_batches run beside a "
                    "full one?). Report them separately, or pass mixed=true to put them in one table anyway."
                )
        channel = protocol.get("channel", {})
        size = _bytes_of(results, stage)
        rows.append({
            "method": results.get("method", "?"),
            "channel": channel.get("name", "?"),
            "latency": latency_of(channel, size),
            "bytes_per_message": size,
            "pose_error_m": pose_error_m(protocol.get("pose_error")),
            **{key: metrics.get(f"{stage}/{key}", float("nan")) for key in AP_KEYS},
            # the bootstrap interval over test scenes (latcoop.evaluation.bootstrap), where the run logged one
            **{f"{key}_{end}": metrics[f"{stage}/{key}_{end}"] for key in AP_KEYS for end in ("lo", "hi")
               if f"{stage}/{key}_{end}" in metrics},
            **{key: metrics.get(f"{stage}/{key}", float("nan")) for key in SKILL_KEYS + REGION_CONFIDENCE_KEYS},
            # AP@0.5 by distance from the ego (test runs with metric.distance_bins): "ap@0.5/0-10m", ...
            **{k.split("/", 1)[1]: v for k, v in metrics.items() if k.startswith(f"{stage}/ap@0.5/")},
            # latcoop stream's timing and message shares (latcoop.run.stream)
            **{k.split("/", 1)[1]: v for k, v in metrics.items() if k.startswith("stream/")},
            "split": stage,
            "frames": frames if frames is not None else float("nan"),
            **({"world": protocol.get("world")} if mixed else {}),
            "run": str(path.parent.relative_to(folder)) or ".",
        })
    rows.sort(key=lambda r: (r["method"], r["channel"], r["latency"], r["pose_error_m"]))
    return rows


def pose_error_m(pose_error: Optional[dict[str, Any]]) -> float:
    """The position error's standard deviation (m) of a run's pose-error model (along the heading;
    0 for none and for results written before pose errors existed)."""
    pose_error = pose_error or {}
    return 0.0 if pose_error.get("name", "none") == "none" else float(pose_error.get("std_x_m", 0.0))


def _has_skill(rows: list[dict[str, Any]]) -> bool:
    return any(r.get("skill_moving") == r.get("skill_moving") for r in rows)  # not all NaN


def markdown(rows: list[dict[str, Any]]) -> str:
    """The rows as a markdown table (AP in percent; bytes per message blank for runs that did not
    record it; skill columns when any run has them, blank where not)."""
    skill = _has_skill(rows)
    posed = any(r.get("pose_error_m") for r in rows)  # a pose-error column only when some run had one
    extra = " skill (moving) | skill (static) | confidence M |" if skill else ""
    header = (
        "| method | channel | latency (frames) |" + (" pose error std (m) |" if posed else "")
        + " bytes/message | AP@0.3 | AP@0.5 | AP@0.7 |" + extra + " split | run |\n"
        "|---|---|---:|" + ("---:|" if posed else "") + "---:|---:|---:|---:|" + ("---:|" * 3 if skill else "") + "---|---|\n"
    )

    def cell(value: float) -> str:
        return "" if value != value else f"{value:.3f}"

    def size(value: float) -> str:
        return "" if value != value else f"{value:.0f}"

    lines = [
        f"| {r['method']} | {r['channel']} | {r['latency']:g} | " + (f"{r['pose_error_m']:g} | " if posed else "")
        + f"{size(r.get('bytes_per_message', float('nan')))} | "
        + " | ".join(f"{100 * r[k]:.1f}" for k in AP_KEYS)
        + ("".join(f" | {cell(r[k])}" for k in SKILL_KEYS) if skill else "")
        + f" | {r['split']} | {r['run']} |"
        for r in rows
    ]
    return header + "\n".join(lines) + "\n" + distance_markdown(rows) + stream_markdown(rows)


def distance_columns(rows: list[dict[str, Any]]) -> list[str]:
    """The AP-by-distance keys present in any row, nearest bin first."""
    keys = {k for r in rows for k in r if k.startswith("ap@0.5/")}
    return sorted(keys, key=lambda k: float(k.split("/", 1)[1].split("-")[0].rstrip("m+")))


def distance_markdown(rows: list[dict[str, Any]]) -> str:
    """AP@0.5 by distance from the ego, one row per run that measured it ('' when none did)."""
    columns = distance_columns(rows)
    if not columns:
        return ""
    header = (
        "\nAP@0.5 by distance from the ego (ground truth and detections whose centre lies in the bin):\n\n"
        "| method | channel | latency (frames) | " + " | ".join(c.split("/", 1)[1] for c in columns) + " |\n"
        "|---|---|---:|" + "---:|" * len(columns) + "\n"
    )
    lines = [
        f"| {r['method']} | {r['channel']} | {r['latency']:g} | "
        + " | ".join(f"{100 * r[c]:.1f}" if c in r and r[c] == r[c] else "" for c in columns)
        + " |"
        for r in rows
        if any(c in r for c in columns)
    ]
    return header + "\n".join(lines) + "\n"


STREAM_COLUMNS = {
    "ms_per_frame": "ms per ego frame", "real_time_factor": "real-time factor", "used_share": "used",
    "late_share": "late", "dropped_share": "dropped", "mean_age_frames": "mean age (frames)",
}


def stream_markdown(rows: list[dict[str, Any]]) -> str:
    """The streamed runs' wall time per ego frame and message shares ('' when none streamed)."""
    streamed = [r for r in rows if "ms_per_frame" in r]
    if not streamed:
        return ""
    header = (
        "\n`latcoop stream` runs (docs/streaming.md):\n\n| method | channel | " + " | ".join(STREAM_COLUMNS.values()) + " | run |\n"
        "|---|---|" + "---:|" * len(STREAM_COLUMNS) + "---|\n"
    )
    shown = lambda k, v: f"{100 * v:.0f} %" if k.endswith("_share") else f"{v:.2f}" if k != "ms_per_frame" else f"{v:.0f}"  # noqa: E731
    lines = [
        f"| {r['method']} | {r['channel']} | " + " | ".join(shown(k, r[k]) for k in STREAM_COLUMNS) + f" | {r['run']} |"
        for r in streamed
    ]
    return header + "\n".join(lines) + "\n"


def to_csv(rows: list[dict[str, Any]]) -> str:
    buffer = io.StringIO()
    fields = list(dict.fromkeys(k for r in rows for k in r))  # runs with and without distance bins
    writer = csv.DictWriter(buffer, fieldnames=fields, restval="")
    writer.writeheader()
    writer.writerows(rows)
    return buffer.getvalue()



def _latency_axis(ax: Any, rows: list[dict[str, Any]]) -> None:
    """Whole frames on the x axis, from 0 to the largest latency shown (a lone point is not a range)."""
    from latcoop.latency.frames import FRAME_S

    top = max([float(r["latency"]) for r in rows] + [1.0])
    ax.set_xlim(-0.5, top + 0.5)
    ax.xaxis.get_major_locator().set_params(integer=True)
    ax.set_xlabel(f"latency tau (frames of {FRAME_S:g} s)")


def _split(rows: list[dict[str, Any]]) -> str:
    return "/".join(sorted({str(r.get("split") or "test") for r in rows})) + " split"


def plot(rows: list[dict[str, Any]], path: Path) -> Path:
    """AP@0.5 and AP@0.7 versus latency, one line per method and latency model."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharex=True)
    series: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for row in rows:
        channel = "fixed" if row["channel"] == "ideal" else row["channel"]  # tau = 0 starts the fixed curve
        series.setdefault((row["method"], channel), []).append(row)
    for ax, key in zip(axes, ("ap@0.5", "ap@0.7"), strict=True):
        for (method, channel), points in sorted(series.items()):
            points = sorted(points, key=lambda r: r["latency"])
            label = method if len({c for _, c in series}) == 1 else f"{method} ({channel})"
            ax.plot([p["latency"] for p in points], [100 * p[key] for p in points], marker="o", label=label)
        ax.set_title(f"{key.upper()} ({_split(rows)})")
        _latency_axis(ax, rows)
        ax.set_ylabel("AP (%)")
        ax.set_ylim(0, min(100, max(100 * r[key] for r in rows) + 5))  # from 0: a small drop looks small
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    return save_figure(fig, path)


def pose_plot(rows: list[dict[str, Any]], path: Path) -> Path:
    """AP@0.5 and AP@0.7 against the pose error's standard deviation, one line per method and latency."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series: dict[tuple[str, float], list[dict[str, Any]]] = {}
    for row in rows:
        series.setdefault((row["method"], row["latency"]), []).append(row)
    methods, taus = sorted({m for m, _ in series}), sorted({t for _, t in series})
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4 + 0.2 * len(series)), sharex=True)
    for ax, key in zip(axes, ("ap@0.5", "ap@0.7"), strict=True):
        for (method, tau), points in sorted(series.items()):  # colour: method; line style: latency
            points = sorted(points, key=lambda r: r["pose_error_m"])
            ax.plot([p["pose_error_m"] for p in points], [100 * p[key] for p in points], marker="o",
                    color=plt.cm.tab10(methods.index(method) % 10), ls=("-", "--", ":", "-.")[taus.index(tau) % 4],
                    label=f"{method}, tau={tau:g}")
        ax.set_title(f"{key.upper()} against pose error ({_split(rows)})")
        ax.set_xlabel("pose error std: x and y (m), yaw (deg), per agent and frame")
        ax.set_ylabel("AP (%)")
        ax.set_ylim(0, min(100, max(100 * r[key] for r in rows) + 5))
        ax.grid(alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=2, fontsize=8, frameon=False)
    return save_figure(fig, path, rect=(0, 0.03 * len(series) / 2 + 0.04, 1, 1))  # room for the legend


def skill_plot(rows: list[dict[str, Any]], path: Path) -> Path:
    """Skill on moving and on static cells versus latency, one line per method."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharex=True, sharey=True)
    series: dict[str, list[dict[str, Any]]] = {}
    for row in rows:
        if row["skill_moving"] == row["skill_moving"]:
            series.setdefault(row["method"], []).append(row)
    for ax, key in zip(axes, ("skill_moving", "skill_static"), strict=True):
        for method, points in sorted(series.items()):
            points = sorted(points, key=lambda r: r["latency"])
            ax.plot([p["latency"] for p in points], [p[key] for p in points], marker="o", label=method)
        ax.axhline(0.0, color="grey", lw=0.8)  # 0 = as good as passing the stale message on
        ax.set_title(f"{key.replace('_', ' on ')} cells (1 - MSE / MSE of the stale message)", fontsize=10)
        _latency_axis(ax, rows)
        ax.set_ylabel("skill (1: the true feature, 0: the stale one)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    return save_figure(fig, path)


def bars(rows: list[dict[str, Any]], path: Path) -> Path:
    """AP@0.5 and AP@0.7 per method as horizontal bars (all rows at one latency), values written on the bars."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = sorted(rows, key=lambda r: r["ap@0.5"])
    names = [r["method"] for r in rows]
    fig, axes = plt.subplots(1, 2, figsize=(11, 0.45 * len(rows) + 1.6), sharey=True)
    for ax, key in zip(axes, ("ap@0.5", "ap@0.7"), strict=True):
        values = [100 * r[key] for r in rows]
        ax.barh(names, values, color="tab:blue")
        for y, value in enumerate(values):
            ax.text(value + 0.5, y, f"{value:.1f}", va="center", fontsize=8)
        ax.set_title(f"{key.upper()} at latency {rows[0]['latency']:g} frames ({_split(rows)})")
        ax.set_xlabel("AP (%)")
        ax.set_xlim(0, 105)
        ax.grid(axis="x", alpha=0.3)
    return save_figure(fig, path)


def write_report(folder: Path, out: Optional[Path] = None, mixed: bool = False) -> dict[str, Path]:
    """Write report.md, report.csv and the plot (see the module docstring) into ``out`` (default: ``folder``)."""
    rows = collect(folder, mixed)
    out = Path(out or folder)
    one_latency = len({r["latency"] for r in rows}) == 1
    posed = len({r["pose_error_m"] for r in rows}) > 1
    paths = {
        "markdown": atomic_write_text(out / "report.md", markdown(rows)),
        "csv": atomic_write_text(out / "report.csv", to_csv(rows)),
        "plot": pose_plot(rows, out / "ap_vs_pose_error.png") if posed
        else bars(rows, out / "ap_by_method.png") if one_latency else plot(rows, out / "ap_vs_latency.png"),
    }
    if _has_skill(rows):
        paths["skill"] = skill_plot(rows, out / "skill_vs_latency.png")
    return paths


REPORT_USAGE = """Usage: latcoop report <runs or multirun folder> [out=<folder>] [mixed=true]

Collects every results.json under the folder (one row per run, which must share one protocol and
world unless mixed=true), prints the AP table and writes report.md, report.csv and the plots (AP
against latency, skill against latency where a compensator logged it) into out= (default: the
folder itself)."""


def report_main(args: list[str]) -> int:
    """CLI: ``latcoop report <folder> [out=<folder>]``."""
    if any(a in ("-h", "--help") for a in args):
        print(REPORT_USAGE)
        return 0
    folders = [a for a in args if not a.startswith(("out=", "mixed="))]
    outs = [a.split("=", 1)[1] for a in args if a.startswith("out=")]
    mixed = [a.split("=", 1)[1].lower() for a in args if a.startswith("mixed=")]
    if len(folders) != 1 or any(m not in ("true", "false") for m in mixed):
        raise LatcoopError(REPORT_USAGE.splitlines()[0])
    folder = Path(folders[0])
    out = writable_folder(outs[0] if outs else folder, "out") if outs or folder.is_dir() else None  # checked before the runs are read
    paths = write_report(folder, out, mixed=bool(mixed) and mixed[-1] == "true")
    print(paths["markdown"].read_text())
    for kind, path in paths.items():
        print(f"{kind}: {path}")
    return 0
