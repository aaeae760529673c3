"""The ``bandwidth`` benchmark preset: which message (compression c, precision) and which compensator
give the best detection at a given link rate, when the message's size sets its latency.

Steps (``steps``), after the full preset's DiscoNet (reused from its run folder):

1. One DiscoNet per message setting, fine-tuned from that DiscoNet with its message bottleneck
   (``Preset.finetune``; c = 0 at float32 too, so every setting has the same budget).
2. Each DiscoNet tested under ``channel=bandwidth`` at every link rate (``Preset.rates_mbit_s``),
   where the latency follows from the setting's bytes per message (``latcoop.latency.message_size``).
3. SyncNet trained on the c = 0 DiscoNet and on the setting with the best mean AP@0.5 over the
   rates (known once step 2 has finished: the plan grows then), and tested the same way.

``write_trade_off`` draws AP@0.5 against the link rate (``ap_vs_rate.png``), one line per setting,
the best per rate marked, and tabulates it (``trade_off.md``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Optional

from latcoop.core.files import atomic_write_text, save_figure
from latcoop.reporting.report import collect

REFERENCE = "c0"  # the uncompressed float32 message: SyncNet is always trained on it (a setting of every preset)


def setting_label(overrides: list[str]) -> str:
    """``c<compression>`` plus ``-<precision>`` when not float32, from a setting's encoder overrides."""
    keys = dict(o.split("=", 1) for o in overrides)
    precision = keys.get("encoder.precision", "float32")
    return f"c{keys.get('encoder.compression', '0')}" + ("" if precision == "float32" else f"-{precision}")


def _test(name: str, ckpt: Path, rates: str, preset: Any, folder: Path, extra: list[str]) -> tuple[str, list[str]]:
    return (name, [
        "test", "-m", f"ckpt_path={ckpt}", *extra, "channel=bandwidth", f"channel.rate_mbit_s={rates}", "logger=none",
        *preset.test, f"hydra.sweep.dir={folder}",
    ])


def steps(preset: Any, runs: Path, evaluate: Path, common: list[str]) -> list[tuple[str, list[str]]]:
    """(name, latcoop arguments) of every step known so far (SyncNet at the best setting appears once
    the DiscoNet sweeps have finished)."""
    train, tuned = runs / "train", runs / "train" / "bandwidth"
    base = train / "disconet" / "checkpoints" / "last.ckpt"
    plan = [
        (f"train-{name}", ["fit", f"method={name}", *common, *preset.detector, f"hydra.run.dir={train / name}"])
        for name in ("single", "disconet")
    ]
    messages = {setting_label(s): s for s in preset.messages}
    labels = list(messages)
    rates = ",".join(f"{r:g}" for r in preset.rates_mbit_s)

    def tune(label: str) -> tuple[str, list[str]]:
        return (f"train-disconet-{label}", [
            "fit", "method=disconet", *messages[label], f"model.init_from={base}", *common, *preset.finetune,
            f"hydra.run.dir={tuned / f'disconet-{label}'}",
        ])

    def syncnet(label: str) -> tuple[str, list[str]]:
        return (f"train-syncnet-{label}", [
            "fit", "method=disconet_syncnet", *messages[label], "model=two_stage",
            f"model.init_from={tuned / f'disconet-{label}' / 'checkpoints' / 'last.ckpt'}", "channel=exponential",
            *common, *preset.compensator, f"hydra.run.dir={tuned / f'syncnet-{label}'}",
        ])

    best = best_setting(evaluate, labels, len(preset.rates_mbit_s))
    compensated = list(dict.fromkeys([REFERENCE] + ([best] if best else [])))
    plan += [tune(label) for label in labels]
    # the single agent, which sends nothing, at any rate: the floor every setting falls to when all is dropped
    plan.append(("test-single", [
        "test", "-m", f"ckpt_path={train / 'single' / 'checkpoints' / 'last.ckpt'}", "channel=fixed", "channel.tau=0",
        "logger=none", *preset.test, f"hydra.sweep.dir={evaluate / 'single'}",
    ]))
    plan += [_test(f"test-disconet-{label}", tuned / f"disconet-{label}" / "checkpoints" / "last.ckpt", rates, preset,
                   evaluate / f"disconet-{label}", [f"tag={label}"]) for label in labels]
    # The runner starts ready steps in plan order: the DiscoNet sweeps before the SyncNet trainings, so
    # that the best setting is known early and its SyncNet trains beside c = 0's, not after it
    plan += [syncnet(label) for label in compensated]
    plan += [_test(f"test-syncnet-{label}", tuned / f"syncnet-{label}" / "checkpoints" / "last.ckpt", rates, preset,
                   evaluate / f"syncnet-{label}", [f"tag={label}"]) for label in compensated]
    return plan


def _rows(evaluate: Path) -> list[dict[str, Any]]:
    """The sweep's rows (``latcoop.reporting.report.collect``) with each run's link rate (NaN: no rate, the single agent)."""
    rows = collect(evaluate)
    for row in rows:
        channel = json.loads((evaluate / row["run"] / "results.json").read_text())["protocol"]["channel"]
        row["rate_mbit_s"] = float(channel.get("rate_mbit_s", math.nan))
    return rows


def _series(row: dict[str, Any]) -> str:
    """'DiscoNet c2', 'DiscoNet + SyncNet c0': a row's setting, from the method and its tag."""
    method = row["method"]
    tag = method.rsplit("[", 1)[1].rstrip("]") if method.endswith("]") else ""
    name = "DiscoNet + SyncNet" if "+syncnet" in method else "DiscoNet" if "disconet" in method else method
    return f"{name} {tag}".strip()


def best_setting(evaluate: Path, labels: list[str], num_rates: int) -> Optional[str]:
    """The DiscoNet setting with the best mean AP@0.5 over the rates, once every one has been tested at every rate."""
    folders = [evaluate / f"disconet-{label}" for label in labels]
    if not folders or any(len(list(f.rglob("results.json"))) != num_rates for f in folders):
        return None
    means = {}
    for label, folder in zip(labels, folders, strict=True):
        values = [json.loads(p.read_text())["metrics"]["test/ap@0.5"] for p in folder.rglob("results.json")]
        means[label] = sum(values) / len(values)
    return max(means, key=means.get)


def trade_off_table(rows: list[dict[str, Any]]) -> str:
    """AP@0.5 per link rate (rows) and setting (columns), the best per rate in bold; a header row of
    bytes per message."""
    rated = [r for r in rows if r["rate_mbit_s"] == r["rate_mbit_s"]]
    names = sorted({_series(r) for r in rated}, key=lambda n: ("SyncNet" in n, n))
    size = {_series(r): r["bytes_per_message"] for r in rated}
    table = {(r["rate_mbit_s"], _series(r)): r for r in rated}
    floor = [r for r in rows if r["rate_mbit_s"] != r["rate_mbit_s"]]
    lines = [
        "| link rate (Mbit/s) | " + " | ".join(names) + " | best |",
        "|---:|" + "---:|" * (len(names) + 1),
        "| bytes / message | " + " | ".join(f"{size[n]:.0f}" for n in names) + " | |",
    ]
    for rate in sorted({r["rate_mbit_s"] for r in rated}):
        cells = {n: table[(rate, n)] for n in names if (rate, n) in table}
        best = max(cells, key=lambda n: cells[n]["ap@0.5"])
        text = [
            "" if n not in cells else
            (f"**{100 * cells[n]['ap@0.5']:.1f}**" if n == best else f"{100 * cells[n]['ap@0.5']:.1f}")
            + f" ({cells[n]['latency']:.1f})"
            for n in names
        ]
        lines.append(f"| {rate:g} | " + " | ".join(text) + f" | {best} |")
    note = (
        f"\nEach cell: AP@0.5 (%) and, in brackets, the mean latency in frames before rounding up and dropping. "
        f"The single agent (sends nothing): {100 * floor[0]['ap@0.5']:.1f}.\n" if floor else "\n"
    )
    return "\n".join(lines) + "\n" + note


def plot(rows: list[dict[str, Any]], path: Path) -> Path:
    """AP@0.5 against the link rate (log axis), one line per setting, the best setting per rate ringed;
    beside it the mean latency each setting meets."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rated = [r for r in rows if r["rate_mbit_s"] == r["rate_mbit_s"]]
    series: dict[str, list[dict[str, Any]]] = {}
    for row in rated:
        series.setdefault(_series(row), []).append(row)
    fig, (ap_ax, tau_ax) = plt.subplots(1, 2, figsize=(12, 4.6), gridspec_kw={"width_ratios": [3, 2]})
    for index, (name, points) in enumerate(sorted(series.items(), key=lambda kv: ("SyncNet" in kv[0], kv[0]))):
        points = sorted(points, key=lambda r: r["rate_mbit_s"])
        style = {"color": plt.cm.tab10(index % 10), "ls": "--" if "SyncNet" in name else "-", "marker": "o", "ms": 4}
        rates = [p["rate_mbit_s"] for p in points]
        ap_ax.plot(rates, [100 * p["ap@0.5"] for p in points], label=f"{name} ({points[0]['bytes_per_message'] / 1e3:.0f} kB)", **style)
        tau_ax.plot(rates, [p["latency"] for p in points], label=name, **style)
    for rate in sorted({r["rate_mbit_s"] for r in rated}):
        best = max((r for r in rated if r["rate_mbit_s"] == rate), key=lambda r: r["ap@0.5"])
        ap_ax.plot([rate], [100 * best["ap@0.5"]], marker="o", ms=12, mfc="none", mec="black", mew=1.5, ls="none",
                   label="best at this rate" if rate == min(r["rate_mbit_s"] for r in rated) else None)
    floor = [r for r in rows if r["rate_mbit_s"] != r["rate_mbit_s"]]
    if floor:
        ap_ax.axhline(100 * floor[0]["ap@0.5"], color="grey", ls=":", label="single agent (sends nothing)")
    top = max([100 * r["ap@0.5"] for r in rows] + [10.0])
    ap_ax.set_ylim(0, min(100, top + 5))
    ap_ax.set_ylabel("AP@0.5 (%)")
    ap_ax.set_title(f"AP@0.5 against link rate ({'/'.join(sorted({r['split'] for r in rows}))} split)")
    tau_ax.set_ylabel("mean latency (frames), before rounding up")
    tau_ax.set_title("latency the message meets")
    for ax in (ap_ax, tau_ax):
        ax.set_xscale("log")
        ax.set_xlabel("median link rate (Mbit/s)")
        ax.grid(alpha=0.3, which="both")
    ap_ax.legend(fontsize=7)
    return save_figure(fig, path)


def write_trade_off(evaluate: Path, out: Path) -> tuple[Path, str]:
    """``ap_vs_rate.png`` and ``trade_off.md`` in ``out`` from the sweep under ``evaluate``; returns the
    plot's path and the table."""
    rows = _rows(evaluate)
    table = trade_off_table(rows)
    atomic_write_text(out / "trade_off.md", "# AP@0.5 against link rate\n\n" + table)
    return plot(rows, out / "ap_vs_rate.png"), table
