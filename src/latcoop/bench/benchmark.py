"""`make benchmark`: train what the paper's comparison needs on the default world, sweep latency, write docs/results/benchmark/.

    python -m latcoop.bench.benchmark --preset full   --out docs/results/benchmark  (the paper's comparison)
    python -m latcoop.bench.benchmark --preset fusers --out docs/results/fusers   (fusers at tau = 0, after full)
    python -m latcoop.bench.benchmark --preset coarse --out runs/benchmark-coarse-report  (the earlier encoder: fusion at 1/8)
    python -m latcoop.bench.benchmark --preset long   --out runs/benchmark-long-report    (4 training epochs instead of 2)
    python -m latcoop.bench.benchmark --preset robustness --out docs/results/robustness  (AP against pose error)
    python -m latcoop.bench.benchmark --preset bandwidth --out docs/results/bandwidth --jobs 2  (latency from message size)
    python -m latcoop.bench.benchmark --preset e2e --out docs/results/e2e         (SyncNet end to end, after full)
    python -m latcoop.bench.benchmark --preset quick  --out runs/bench-quick      (small budgets, for iterating)

Measured durations are in docs/results/benchmark/benchmark.md and docs/experiments.md.

``--jobs N`` runs up to N steps side by side (each at cores / N threads), each once the trainings
whose checkpoints it reads have finished. Every step is one `latcoop` command in its own process
(so peak memory is per step), logged to ``<out>/logs/<step>.log``; the exact commands, wall times,
date and machine go to ``<out>/benchmark.md`` next to the report table, CSV and AP-versus-latency plot.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shlex
import sys
import time
from pathlib import Path

from latcoop.bench import bandwidth as benchmark_bandwidth
from latcoop.bench import objects as benchmark_objects
from latcoop.bench.presets import COMMON, PRESETS, Preset
from latcoop.bench.runner import arg_value, finished, recorded_wall, run_plan
from latcoop.core.files import atomic_write_text, portable
from latcoop.reporting.learning_curve import learning_curves
from latcoop.reporting.report import collect, write_report


def steps(preset: Preset, runs: Path, evaluate: Path) -> list[tuple[str, list[str]]]:
    """(name, latcoop arguments) of every step, in order; evaluations go under ``evaluate``."""
    if preset.rates_mbit_s:
        return benchmark_bandwidth.steps(preset, runs, evaluate, COMMON)
    train = runs / "train"
    ckpt = {name: train / name / "checkpoints" / "last.ckpt" for name in ("single", "disconet", *preset.compensators)}
    plan: list[tuple[str, list[str]]] = []
    detectors = ("disconet",) if preset.end_to_end else ("single", "disconet", *preset.fusers)
    for name in detectors:
        plan.append((f"train-{name}", ["fit", f"method={name}", *COMMON, *preset.detector, f"hydra.run.dir={train / name}"]))
    if preset.end_to_end:
        return plan + end_to_end_steps(preset, ckpt["disconet"], train, evaluate)
    if preset.objects:
        return plan + benchmark_objects.steps(preset, train, evaluate)
    distilled = []
    if preset.distill:
        if "early" not in preset.fusers:
            raise ValueError("Preset.distill needs 'early' in Preset.fusers: the early-fusion detector is the teacher.")
        # DiscoNet's recipe: the frozen early-fusion detector's feature supervises the fused map
        teacher = train / "early" / "checkpoints" / "last.ckpt"
        plan.append(("train-disconet_kd", [
            "fit", "method=disconet", f"model.teacher={teacher}", *COMMON, *preset.detector,
            f"hydra.run.dir={train / 'disconet_kd'}",
        ]))
        distilled = ["disconet_kd"]
    for comp in preset.compensators:
        # The release's two-stage recipe: freeze the trained DiscoNet, train the compensator under
        # random latency (exponential, mean 5 frames, clipped to 10: the paper's test-time model).
        plan.append((f"train-{comp}", [
            "fit", f"method=disconet_{comp}", "model=two_stage", f"model.init_from={ckpt['disconet']}",
            "channel=exponential", *COMMON, *preset.compensator, f"hydra.run.dir={train / comp}",
        ]))
    taus = ",".join(str(t) for t in preset.taus)
    sweeps = [
        ("single", ckpt["single"], []),
        ("disconet", ckpt["disconet"], []),
        ("late", ckpt["single"], ["method=late"]),
        *[(name, train / name / "checkpoints" / "last.ckpt", []) for name in (*preset.fusers, *distilled)],
    ]
    if preset.compensators:
        sweeps += [("late_kalman", ckpt["single"], ["method=late_kalman"]), ("disconet_syncnet", ckpt["syncnet"], [])]
    if preset.pose_stds:
        return plan + pose_sweeps(preset, sweeps, evaluate)
    for name, path, extra in sweeps:
        swept = taus
        if name == "late_kalman" and preset.kalman_taus:
            swept = ",".join(str(t) for t in preset.kalman_taus)
        plan.append((f"test-{name}", [
            "test", "-m", f"ckpt_path={path}", *extra, "channel=fixed", f"channel.tau={swept}", "logger=none",
            *preset.test, f"hydra.sweep.dir={evaluate / name}",
        ]))
    ablation = ",".join(str(t) for t in preset.ablation_taus)
    for comp in (c for c in preset.compensators if c != "syncnet" and preset.ablation_taus):
        plan.append((f"test-disconet_{comp}", [
            "test", "-m", f"ckpt_path={ckpt[comp]}", "channel=fixed", f"channel.tau={ablation}", "logger=none",
            *preset.test, f"hydra.sweep.dir={evaluate / ('disconet_' + comp)}",
        ]))
    return plan


# The end-to-end preset's trainings (run folder -> overrides after experiment=syncnet_e2e): the recipe,
# and its fair baseline, the same fine-tuning with no compensator (so no feature target to render)
E2E_TRAININGS = {"syncnet_e2e": [], "disconet_e2e": ["method=disconet", "data.supervision=current"]}
# ... on the two CPU processes of 4 samples its published rows trained on (the recipe names no hardware)
E2E_TRAINER = ["trainer=ddp_cpu", "data.batch_size=4"]


def end_to_end_steps(preset: Preset, disconet: Path, train: Path, evaluate: Path) -> list[tuple[str, list[str]]]:
    """experiment=syncnet_e2e and its fair baseline on the trained DiscoNet, and the sweeps of all three."""
    plan = []
    for name, extra in E2E_TRAININGS.items():
        plan.append((f"train-{name}", [
            "fit", "experiment=syncnet_e2e", *E2E_TRAINER, *extra, f"model.init_from={disconet}", "logger=csv", "test_after_fit=false",
            f"hydra.run.dir={train / name}",
        ]))
    taus = ",".join(str(t) for t in preset.taus)
    # the tag tells the fine-tuned DiscoNet from the frozen one in the report (same components)
    compensated = train / "syncnet_e2e" / "checkpoints" / "last.ckpt"
    for name, path, tag in (("disconet", disconet, []),
                            ("disconet_syncnet_e2e", compensated, ["tag=e2e"]),
                            # the same checkpoint without its compensator: what the compensator itself adds
                            ("disconet_syncnet_e2e_bypassed", compensated, ["tag=e2e", "model.bypass_compensator=true"]),
                            ("disconet_e2e", train / "disconet_e2e" / "checkpoints" / "last.ckpt", ["tag=e2e"])):
        plan.append((f"test-{name}", [
            "test", "-m", f"ckpt_path={path}", *tag, "channel=fixed", f"channel.tau={taus}", "logger=none", *preset.test,
            f"hydra.sweep.dir={evaluate / name}",
        ]))
    return plan


def pose_sweeps(preset: Preset, sweeps: list[tuple[str, Path, list[str]]], evaluate: Path) -> list[tuple[str, list[str]]]:
    """One latency sweep per method and pose-error std (0: no pose error; s: gaussian, s m in x
    and y and s deg in yaw, as OpenCOOD's 0.2 m / 0.2 deg)."""
    plan = []
    for name, path, extra in sweeps:
        for std in preset.pose_stds:
            noise = ["pose_error=none"] if std == 0 else [
                "pose_error=gaussian", f"pose_error.std_x_m={std:g}", f"pose_error.std_y_m={std:g}", f"pose_error.std_yaw_deg={std:g}"]
            plan.append((f"test-{name}-pose{std:g}", [
                "test", "-m", f"ckpt_path={path}", *extra, *noise, "channel=fixed", f"channel.tau={','.join(map(str, preset.taus))}",
                "logger=none", *preset.test, f"hydra.sweep.dir={evaluate / f'{name}-pose{std:g}'}",
            ]))
    return plan


def speed_table(runs: Path, folders: list[Path]) -> str:
    """Training throughput, inference time per ego frame and peak memory of every step, from results.json."""
    lines = [
        "| run | method | train samples/s | train link-steps/s | test ms / ego frame | peak RSS (MB) |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for path in sorted(p for folder in folders for p in folder.rglob("results.json")):
        results = json.loads(path.read_text())
        speed = results.get("speed", {})
        lines.append(
            f"| {path.parent.relative_to(runs)} | {results['method']} | {speed.get('train_samples_per_s', '')} | "
            f"{speed.get('train_link_steps_per_s', '')} | {speed.get('test_ms_per_ego_frame', '')} | "
            f"{speed.get('peak_rss_mb', '')} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--preset", choices=sorted(PRESETS), default="full")
    parser.add_argument("--plan", action="store_true", help="print every step's latcoop command and stop")
    parser.add_argument(
        "--report-only", action="store_true", help="run nothing: write the report from the steps already finished"
    )
    parser.add_argument("--out", type=Path, default=Path("docs/results/benchmark"))
    parser.add_argument("--runs", type=Path, default=None, help="run folders (default: runs/benchmark, quick: runs/benchmark-quick)")
    parser.add_argument(
        "--jobs", type=int, default=1,
        help="steps run side by side, each once the trainings it reads have finished (threads: cores / jobs)",
    )
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error(f"--jobs {args.jobs}: at least 1 step must run at a time")
    # full and fusers share one folder so that fusers reuses full's single and DiscoNet training
    shared = "benchmark" if args.preset in ("full", "fusers", "robustness", "bandwidth", "e2e", "objects") else f"benchmark-{args.preset}"
    runs = (args.runs or Path(os.environ.get("LATCOOP_RUNS", "runs")) / shared).resolve()
    out = args.out.resolve()
    evaluate = runs / f"eval-{args.preset}"
    preset = PRESETS[args.preset]

    def make_plan() -> list[tuple[str, list[str]]]:
        return steps(preset, runs, evaluate)

    plan = make_plan()
    if args.plan:
        for name, step_args in plan:
            print(f"{name}\tlatcoop {shlex.join(step_args)}{'  (done)' if finished(step_args) else ''}")
        if preset.rates_mbit_s and not any(n.startswith("train-syncnet-") and n != "train-syncnet-c0" for n, _ in plan):
            print("(then SyncNet on the best DiscoNet setting, once every DiscoNet sweep has finished)")
        return 0
    started = time.strftime("%Y-%m-%d %H:%M:%S")
    begin = time.perf_counter()
    missing: list[str] = []
    if args.report_only:
        missing = [name for name, step_args in plan if not finished(step_args)]
        if len(missing) == len(plan):  # before the world statistics, which generate the scenes
            print(
                f"latcoop: error: --report-only found no finished step of preset {args.preset} under {runs}: run the "
                "benchmark first, or point --runs at the folder that holds its runs.",
                file=sys.stderr,
            )
            return 2
        print(f"report only; not run yet: {', '.join(missing) or 'none'}", flush=True)
        walls = {name: recorded_wall(a) for name, a in plan if name not in missing}
        reused = set(walls)
    else:
        walls, reused = run_plan(make_plan, out / "logs", args.jobs)
        for log in (out / "logs").glob("*.log"):  # committed with the pages: no path of this machine in them
            atomic_write_text(log, portable(log.read_text(errors="replace"), runs=runs))
    plan = [(name, a) for name, a in make_plan() if name in walls]
    total = time.perf_counter() - begin
    world = world_statistics(out)
    figure = write_report(evaluate, out)["plot"].name
    trained = [Path(arg_value(a, "hydra.run.dir")) for _, a in plan if a[0] == "fit"]  # this preset's trainings only
    not_run = (
        f"- not run (`--report-only`): {', '.join(missing)}\n" if missing else ""
    )
    commands = "\n".join(
        f"latcoop {shlex.join(a)}   # {walls[n]:.0f} s{' (reused from an earlier invocation)' if n in reused else ''}"
        for n, a in plan
    )
    rows = collect(evaluate)
    stage2 = {comp: runs / "train" / comp for comp in preset.compensators}
    if preset.end_to_end:
        stage2 = {name: runs / "train" / name for name in E2E_TRAININGS}
    trade_off = ""
    if preset.objects:
        stage2 = {name: runs / "train" / name for name in benchmark_objects.TRAININGS}
        trade_off = benchmark_objects.recovery_section(evaluate, out, preset.taus)
    if preset.rates_mbit_s:
        folders = [Path(arg_value(a, "hydra.run.dir")) for n, a in plan if n.startswith("train-syncnet-")]
        stage2 = {folder.name: folder for folder in folders}
        rate_plot, table = benchmark_bandwidth.write_trade_off(evaluate, out)
        trade_off = f"## AP@0.5 against link rate ([{rate_plot.name}]({rate_plot.name}), [trade_off.md](trade_off.md))\n\n{table}\n"
    curves = learning_curves(stage2, out)
    curve_section = (
        f"## Stage-2 learning curves ([stage2_curve.png](stage2_curve.png))\n\nValidation split, under the training "
        f"latency model, after every stage-2 epoch:\n\n{curves['markdown']}\n"
        if curves["plot"]
        else ""
    )
    machine = f"{platform.node()}, {platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}"
    jobs = f" --jobs {args.jobs}" if args.jobs > 1 else ""
    text = (
        f"# latcoop benchmark ({args.preset})\n\n"
        f"Produced by `python -m latcoop.bench.benchmark --preset {args.preset} --out {args.out}{jobs}` "
        f"(`make {'benchmark' if args.preset == 'full' else 'benchmark-' + args.preset}`).\n\n"
        f"- started: {started}; wall time of this invocation: {total / 60:.1f} min ({len(plan) - len(reused)} of "
        f"{len(plan)} steps run, the others reused); sum of all steps' "
        f"wall times (reused steps as first measured): {sum(walls.values()) / 60:.1f} min\n{not_run}- machine: {machine}\n"
        f"- world: `data=default` (synthetic); test split; AP protocol: {json.dumps(collect_protocol(evaluate))}\n"
        f"- {len(rows)} evaluation runs; table: [report.md](report.md), CSV: [report.csv](report.csv), "
        f"plot: [{figure}]({figure})\n\n"
        f"## The world (test split; [world_stats.json](world_stats.json))\n\n{world}\n"
        f"{trade_off}## Results\n\n{(out / 'report.md').read_text()}\n{curve_section}"
        f"## Speed and memory (same run)\n\n{speed_table(runs, [*trained, evaluate])}\n"
        f"## Commands (in order, with wall times)\n\n```\n{commands}\n```\n"
    )
    atomic_write_text(out / "benchmark.md", portable(text, runs=runs))
    print(f"wrote {out / 'benchmark.md'} ({total / 60:.1f} min)")
    return 0


def world_statistics(out: Path) -> str:
    """Who sees the default world's cars and how far they move (``latcoop.bench.world_stats``), written to
    ``<out>/world_stats.json``; returns the markdown table."""
    from latcoop.bench.world_stats import markdown, measure

    result = measure("default", split="test", speed_scenes=0)
    atomic_write_text(out / "world_stats.json", portable(json.dumps(result, indent=2) + "\n"))
    return markdown({"default (test)": result})


def collect_protocol(evaluate: Path) -> dict:
    """The shared evaluation protocol of the sweep (all runs agree; `collect` checked it)."""
    first = next(evaluate.rglob("results.json"))
    protocol = json.loads(first.read_text())["protocol"]
    return {k: protocol.get(k) for k in ("metric", "range_m", "gt_rule", "history")}


if __name__ == "__main__":
    sys.exit(main())
