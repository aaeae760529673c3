"""The compensation rounds of 2026-12-17: SyncNet with and without warp, VE and FASE, and the
ceiling (round ``warp``); SyncNet with a cost volume and with flow supervision (round ``motion``).

Runs nothing itself: it lists the exact commands that made the runs (run them first, one or two at
a time), then writes ``<out>/report.md`` (``latcoop report`` of the evaluations), the recovery and
skill tables computed from those results, and the stage-2 learning curves (``stage2_curve.png``).

    python benchmarks/compensation_report.py --runs runs --round motion
    python benchmarks/compensation_report.py --runs runs --round motion --plan     (the commands only)
"""

from __future__ import annotations

import argparse
import json
import platform
import shlex
import time
from pathlib import Path

from latcoop.benchmark import COMMON, COMPENSATOR
from latcoop.benchmark import DETECTOR as BENCH_DETECTOR
from latcoop.io import atomic_write_text
from latcoop.learning_curve import learning_curves
from latcoop.report import collect, write_report

# The benchmark's own budgets, so this round trains exactly as `make benchmark` does.
DETECTOR = shlex.join([*COMMON, *BENCH_DETECTOR])
TRAIN = shlex.join(["channel=exponential", *COMMON, *COMPENSATOR])


# Where each training ran, per round (the folders of the commands below). Round "warp" (2026-12-17,
# morning): the no-warp SyncNet ran when warp was still off by default, in the benchmark's own
# syncnet folder. Round "motion" (2026-12-17, late morning): the same DiscoNet retrained, SyncNet
# with the cost volume (and, stopped early, with a moving LSTM state or flow supervision), and the
# ceiling of a perfect flow alone.
ROUNDS = {
    "warp": {
        "out": "docs/results/compensation",
        "eval": "benchmark/eval-full",
        "folders": {
            "disconet": "benchmark/train/disconet",
            "syncnet": "diag/syncnet_warp",
            "syncnet_nowarp": "benchmark/train/syncnet",
            "syncnet_motion": "diag/syncnet_warp_motion",
            "ve": "benchmark/train/ve",
            "fase": "benchmark/train/fase",
        },
    },
    "motion": {
        "out": "docs/results/compensation_motion",
        "eval": "r3/eval",
        "folders": {
            "disconet": "benchmark/train/disconet",
            "syncnet_corr2": "r3/syncnet_corr2",
            "syncnet_corr2_ws": "r3/syncnet_corr2_ws",
            "syncnet_corr2_flow": "r3/syncnet_corr2_flow",
            "quick_base": "r3/quick_base",
            "quick_corr2": "r3/quick_corr2",
        },
    },
}


def commands(runs: Path, round_name: str = "warp") -> list[tuple[str, str]]:
    """(name, command) of every run a round's report reads, in the order they ran (``runs``: the runs root)."""
    spec = ROUNDS[round_name]
    folder = {name: runs / path for name, path in spec["folders"].items()}
    last = {name: path / "checkpoints" / "last.ckpt" for name, path in folder.items()}
    evaluate = runs / spec["eval"]
    stage2 = f"model=two_stage model.init_from={last['disconet']} {TRAIN}"

    def sweep(name: str, path: Path, taus: str, extra: str = "") -> str:
        return (f"latcoop test -m ckpt_path={path} {extra}channel=fixed channel.tau={taus} logger=none "
                f"hydra.sweep.dir={evaluate / name}")

    train_disconet = ("train-disconet", f"latcoop fit method=disconet {DETECTOR} hydra.run.dir={folder['disconet']}")
    if round_name == "motion":
        corr = "compensator.correlation=2"
        # the A/B of the cost volume: 100 steps on DiscoNet's epoch-1 checkpoint (best-000.ckpt, copied)
        quick = (f"model=two_stage model.init_from={runs / 'r3' / 'disconet_e1.ckpt'} channel=exponential "
                 f"{shlex.join(COMMON)} trainer.max_epochs=2 trainer.limit_train_batches=50 trainer.limit_val_batches=6")
        return [
            ("train-quick_base", f"latcoop fit method=disconet_syncnet {quick} hydra.run.dir={folder['quick_base']}"),
            ("train-quick_corr2", f"latcoop fit method=disconet_syncnet {quick} {corr} hydra.run.dir={folder['quick_corr2']}"),
            train_disconet,
            ("train-syncnet_corr2", f"latcoop fit method=disconet_syncnet {stage2} {corr} hydra.run.dir={folder['syncnet_corr2']}"),
            ("train-syncnet_corr2_ws (stopped after 150 of 400 steps)", f"latcoop fit method=disconet_syncnet {stage2} {corr} "
             f"compensator.warp_state=true hydra.run.dir={folder['syncnet_corr2_ws']}"),
            ("train-syncnet_corr2_flow (stopped after 200 of 400 steps)", f"latcoop fit method=disconet_syncnet {stage2} {corr} "
             f"model.flow_weight=1.0 hydra.run.dir={folder['syncnet_corr2_flow']}"),
            ("test-disconet", sweep("disconet", last["disconet"], "0,1,3,5,7,10")),
            ("test-disconet_syncnet_corr2", sweep("disconet_syncnet_corr2", last["syncnet_corr2"], "1,3,5,7,10", "tag=corr2 ")),
            ("test-disconet_oracle_flow", sweep("disconet_oracle_flow", last["disconet"], "1,5,10", "model.oracle=flow ")),
        ]
    return [
        train_disconet,
        ("train-syncnet_nowarp", f"latcoop fit method=disconet_syncnet {stage2} compensator.warp=false hydra.run.dir={folder['syncnet_nowarp']}"),
        ("train-syncnet", f"latcoop fit method=disconet_syncnet {stage2} hydra.run.dir={folder['syncnet']}"),
        ("train-syncnet_motion (stopped after 200 of 400 steps)", f"latcoop fit method=disconet_syncnet {stage2} data.supervision=motion hydra.run.dir={folder['syncnet_motion']}"),
        ("train-ve", f"latcoop fit method=disconet_ve {stage2} hydra.run.dir={folder['ve']}"),
        ("train-fase", f"latcoop fit method=disconet_fase {stage2} hydra.run.dir={folder['fase']}"),
        ("test-disconet", sweep("disconet", last["disconet"], "0,1,3,5,7,10")),
        ("test-disconet_syncnet", sweep("disconet_syncnet", last["syncnet"], "0,1,3,5,7,10")),
        ("test-disconet_syncnet_nowarp", sweep("disconet_syncnet_nowarp", last["syncnet_nowarp"], "0,1,3,5,7,10", "tag=nowarp ")),
        ("test-disconet_oracle_motion", sweep("disconet_oracle_motion", last["disconet"], "1,3,5,7,10", "model.oracle=true data.supervision=motion ")),
        ("test-disconet_ve", sweep("disconet_ve", last["ve"], "1,5")),
        ("test-disconet_fase", sweep("disconet_fase", last["fase"], "1,5")),
    ]


def recovery_table(rows: list[dict]) -> str:
    """AP@0.5 per method and tau, with recovery = (method - DiscoNet) / (DiscoNet at 0 - DiscoNet)."""
    ap = {(r["method"], r["latency"]): r for r in rows}
    base = "bev_unet/disconet+none/anchor"
    taus = sorted({r["latency"] for r in rows if r["method"] == base})
    methods = sorted({r["method"] for r in rows}, key=lambda m: (m != base, m))
    lines = [
        "| method | " + " | ".join(f"tau = {t:g}" for t in taus) + " |",
        "|---|" + "---:|" * len(taus),
    ]
    for method in methods:
        cells = []
        for tau in taus:
            row = ap.get((method, tau))
            if row is None:
                cells.append("")
                continue
            cell = f"{100 * row['ap@0.5']:.1f}"
            if method != base and tau > 0 and (base, tau) in ap and (base, 0) in ap:
                lost = ap[base, 0]["ap@0.5"] - ap[base, tau]["ap@0.5"]
                cell += f" ({100 * (row['ap@0.5'] - ap[base, tau]['ap@0.5']) / lost:.0f} %)"
            if row.get("skill_moving") == row.get("skill_moving"):
                cell += f" s={row['skill_moving']:.2f}"
            cells.append(cell)
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=Path, default=Path("runs"), help="the runs root (LATCOOP_RUNS)")
    parser.add_argument("--round", choices=sorted(ROUNDS), default="motion", help="which round's runs")
    parser.add_argument("--out", type=Path, default=None, help="default: the round's folder under docs/results/")
    parser.add_argument("--plan", action="store_true", help="print the commands and stop")
    args = parser.parse_args(argv)
    spec = ROUNDS[args.round]
    args.out = args.out or Path(spec["out"])
    plan = commands(args.runs.resolve(), args.round)
    if args.plan:
        print("\n".join(f"{name}\t{command}" for name, command in plan))
        return 0
    args.out.mkdir(parents=True, exist_ok=True)
    evaluate = args.runs / spec["eval"]
    write_report(evaluate, args.out)
    rows = collect(evaluate)
    curves = learning_curves({n: args.runs / path for n, path in spec["folders"].items() if n != "disconet"}, args.out)
    walls = {r["run"]: json.loads((evaluate / r["run"] / "results.json").read_text()).get("wall_s") for r in rows}
    text = [
        f"# Compensation round `{args.round}` (generated by benchmarks/compensation_report.py --round {args.round})",
        "",
        f"Written {time.strftime('%Y-%m-%d %H:%M')} on {platform.node()} ({platform.machine()}); the runs ran two to four at a "
        "time on this 2-core machine (1 thread each), so wall times are indicative only.",
        "",
        "## AP@0.5 on the test split, fixed tau on every link (recovery of DiscoNet's loss in brackets, s = skill on moving cells)",
        "",
        recovery_table(rows),
        "Full table (AP@0.3/0.5/0.7, skill, confidence M, AP by distance): [report.md](report.md), [report.csv](report.csv).",
        "",
        "## Stage-2 learning curves (validation: 6 batches at the training latency, every 50 steps)",
        "",
        curves["markdown"] or "(no curves found)",
        "![stage-2 curves](stage2_curve.png)" if curves["plot"] else "",
        "",
        "## Commands",
        "",
        *[f"- {name}: `{command}`" for name, command in plan],
        "",
        "## Wall time of each evaluation (s)",
        "",
        *[f"- {run}: {wall}" for run, wall in sorted(walls.items())],
        "",
    ]
    atomic_write_text(args.out / "benchmark.md", "\n".join(text))
    print(f"wrote {args.out / 'benchmark.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
