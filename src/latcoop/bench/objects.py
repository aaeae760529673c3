"""`make benchmark-objects`: the compensators that move objects, against the frozen DiscoNet, the
same DiscoNet fine-tuned without a compensator, and late fusion with and without Kalman; every
compensated row beside its bypassed twin (the same checkpoint, ``model.bypass_compensator=true``).

Its steps reuse `make benchmark`'s DiscoNet and single-agent detector (the same run folders).
"""

from __future__ import annotations

from pathlib import Path

from latcoop.bench.presets import Preset

# run folder -> (experiment, the checkpoint its model.init_from names: a run folder or "disconet")
TRAININGS = {
    "bev_flow": ("bev_flow", "disconet"),
    "bev_flow_e2e": ("bev_flow_e2e", "bev_flow"),
    # not "disconet_e2e": make benchmark-e2e's fair baseline (another recipe) has that folder
    "finetune_e2e": ("finetune_e2e", "disconet"),
}
# the end-to-end stage again with other seeds (the same stage-1 estimator): its spread. The global
# seed alone changes nothing here (every weight is loaded; the data order and the latency draws have
# seeds of their own: seeds 43 and 44 trained bit-identical models), so all three move together.
SEEDS = (43, 44)
# evaluation family -> (checkpoint's run folder, extra overrides); the tag keeps a fine-tuned
# DiscoNet apart from the frozen one in the report (same components)
SWEEPS = {
    "disconet": ("disconet", []),
    "disconet_bev_flow": ("bev_flow", []),
    "disconet_box_flow": ("disconet", ["method=disconet_box_flow"]),  # no weights of its own: the frozen DiscoNet's
    "disconet_bev_flow_e2e": ("bev_flow_e2e", ["tag=e2e"]),
    "disconet_bev_flow_e2e_bypassed": ("bev_flow_e2e", ["tag=e2e", "model.bypass_compensator=true"]),
    "disconet_e2e": ("finetune_e2e", ["tag=e2e"]),
    "late": ("single", ["method=late"]),
    "late_kalman": ("single", ["method=late_kalman"]),
    "late_kalman_heading": ("single", ["method=late_kalman_heading"]),
}
# the families also evaluated under random latency (channel=exponential, mean 5) and on the fresh world
ALSO = ("disconet", "disconet_bev_flow", "disconet_bev_flow_e2e", "disconet_bev_flow_e2e_bypassed", "disconet_e2e")
# the report's rows: (family, label) and each compensated family's bypassed twin
ROWS = [
    ("disconet", "DiscoNet (`none`)"),
    ("disconet_bev_flow", "DiscoNet + `bev_flow`, two-stage (DiscoNet frozen)"),
    ("disconet_box_flow", "DiscoNet + `box_flow` (the senders' tracked boxes; DiscoNet as it is)"),
    ("disconet_e2e", "DiscoNet fine-tuned under latency, no compensator (fair baseline)"),
    ("disconet_bev_flow_e2e_bypassed", "DiscoNet + `bev_flow` end to end, compensator bypassed"),
    ("disconet_bev_flow_e2e", "DiscoNet + `bev_flow` end to end (`experiment=bev_flow_e2e`)"),
    ("late", "late fusion (newest boxes)"),
    ("late_kalman", "late fusion + `kalman`"),
    ("late_kalman_heading", "late fusion + `kalman` along the heading (`method=late_kalman_heading`)"),
]
# (two-stage bev_flow and box_flow bypassed are the frozen DiscoNet itself: the same weights)
TWINS = {"disconet_bev_flow": "disconet", "disconet_box_flow": "disconet", "disconet_bev_flow_e2e": "disconet_bev_flow_e2e_bypassed", "late_kalman": "late", "late_kalman_heading": "late"}


def steps(preset: Preset, train: Path, evaluate: Path) -> list[tuple[str, list[str]]]:
    """The trainings (after the detectors) and every evaluation of the preset."""
    ckpt = lambda name: train / name / "checkpoints" / "last.ckpt"  # noqa: E731
    plan = []
    for name, (experiment, source) in TRAININGS.items():
        plan.append((f"train-{name}", [
            "fit", f"experiment={experiment}", f"model.init_from={ckpt(source)}", "logger=csv", "test_after_fit=false",
            f"hydra.run.dir={train / name}",
        ]))
    for seed in SEEDS:
        plan.append((f"train-bev_flow_e2e_s{seed}", [
            "fit", "experiment=bev_flow_e2e", f"model.init_from={ckpt('bev_flow')}", f"seed={seed}",
            f"data.shuffle_seed={seed}", f"channel.seed={seed}", "logger=csv",
            "test_after_fit=false", f"hydra.run.dir={train / f'bev_flow_e2e_s{seed}'}",
        ]))
    taus = ",".join(str(t) for t in preset.taus)
    for seed in SEEDS:
        for suffix, extra in (("", []), ("_bypassed", ["model.bypass_compensator=true"])):
            plan.append((f"test-disconet_bev_flow_e2e_s{seed}{suffix}", [
                "test", "-m", f"ckpt_path={ckpt(f'bev_flow_e2e_s{seed}')}", "tag=e2e", *extra, "channel=fixed",
                f"channel.tau={taus}", "logger=none", *preset.test,
                f"hydra.sweep.dir={evaluate.parent / 'eval-objects-seeds' / f'disconet_bev_flow_e2e_s{seed}{suffix}'}",
            ]))
    for name, (source, extra) in SWEEPS.items():
        plan.append((f"test-{name}", [
            "test", "-m", f"ckpt_path={ckpt(source)}", *extra, "channel=fixed", f"channel.tau={taus}", "logger=none",
            *preset.test, f"hydra.sweep.dir={evaluate / name}",
        ]))
    for name in ALSO:
        source, extra = SWEEPS[name]
        plan.append((f"test-{name}-exponential", [
            "test", f"ckpt_path={ckpt(source)}", *extra, "channel=exponential", "logger=none", *preset.test,
            f"hydra.run.dir={evaluate / (name + '-exponential')}",
        ]))
    for name in ALSO:
        source, extra = SWEEPS[name]
        plan.append((f"test-{name}-fresh", [
            "test", "-m", f"ckpt_path={ckpt(source)}", *extra, "data=fresh", "channel=fixed", f"channel.tau={taus}",
            "logger=none", *preset.test, f"hydra.sweep.dir={evaluate.parent / 'eval-objects-fresh' / name}",
        ]))
    return plan


def recovery_section(evaluate: Path, out: Path, taus: list[int]) -> str:
    """The recovery tables (AP@0.5 and AP@0.7, each with the recovery of the frozen DiscoNet's loss
    and the compensator's own share against its bypassed twin), the random-latency rows, and the
    fresh world's tables (its own report, ``<out>/fresh/``, since another world cannot share one)."""
    from latcoop.evaluation.recovery import family, recovery_markdown
    from latcoop.reporting.report import collect, write_report

    rows = collect(evaluate)
    text = "## Recovery (the frozen DiscoNet's loss won back; own: the compensator's, against its bypassed twin)\n\n"
    for key in ("ap@0.5", "ap@0.7"):
        text += f"{key.upper()}, test split:\n\n" + recovery_markdown(rows, ROWS, "disconet", TWINS, taus, key) + "\n"
    random = [r for r in rows if r["channel"] == "exponential"]
    if random:
        text += "Under random latency (`channel=exponential`, mean 5 frames, clipped to 10):\n\n| row | AP@0.5 | AP@0.7 |\n|---|---:|---:|\n"
        labels = dict(ROWS)
        text += "".join(f"| {labels[family(r).removesuffix('-exponential')]} | {100 * r['ap@0.5']:.1f} | {100 * r['ap@0.7']:.1f} |\n"
                        for r in random) + "\n"
    text += motion_error_section(evaluate, out)
    seeds = evaluate.parent / "eval-objects-seeds"
    if seeds.is_dir() and any(seeds.rglob("results.json")):
        text += seed_table(rows, collect(seeds), taus)
    fresh = evaluate.parent / "eval-objects-fresh"
    if fresh.is_dir() and any(fresh.rglob("results.json")):
        write_report(fresh, out / "fresh")
        rows = collect(fresh)
        text += "### The fresh test world (`data=fresh`, declared before this run; [fresh/report.md](fresh/report.md))\n\n"
        for key in ("ap@0.5", "ap@0.7"):
            text += f"{key.upper()}:\n\n" + recovery_markdown(rows, ROWS, "disconet", TWINS, taus, key) + "\n"
    return text


def motion_error_section(evaluate: Path, out: Path) -> str:
    """How well the estimators know where each car goes (``latcoop.evaluation.motion_error``, test split): the
    two-stage and end-to-end sweeps' motion errors by latency, written to ``<out>/motion_error.json``."""
    import json

    from latcoop.core.files import atomic_write_text

    table: dict[str, dict[str, dict[str, float]]] = {}
    for family in ("disconet_bev_flow", "disconet_bev_flow_e2e"):
        for path in sorted((evaluate / family).glob("*/results.json")):
            results = json.loads(path.read_text())
            tau = results["protocol"]["channel"].get("tau")
            metrics = {k.split("/", 1)[1]: round(v, 4) for k, v in results["metrics"].items()
                       if k.startswith("test/") and ("motion_error" in k or "velocity_error" in k)}
            if tau and metrics:
                table.setdefault(family, {})[f"tau{tau}"] = metrics
    if not table:
        return ""
    atomic_write_text(out / "motion_error.json", json.dumps(table, indent=2) + "\n")
    keys = ("motion_error_m", "velocity_error_mps", "motion_error_m@speed1-5", "motion_error_m@speed5-10",
            "motion_error_m@speed10-15", "motion_error_m@speed15+", "motion_error_m_parked")
    lines = ["| row | tau | " + " | ".join(keys) + " |", "|---|---:|" + "---:|" * len(keys)]
    for family, by_tau in table.items():
        for tau, metrics in by_tau.items():
            lines.append(f"| {family} | {tau[3:]} | " + " | ".join(f"{metrics[k]:.2f}" if k in metrics else "" for k in keys) + " |")
    return ("How well the estimate knows where each car goes (test split, the moving cars' cells; metres at "
            "the ego's present, m/s per second of latency; [motion_error.json](motion_error.json)):\n\n"
            + "\n".join(lines) + "\n\n")


def seed_table(rows: list[dict], seed_rows: list[dict], taus: list[int]) -> str:
    """Mean and range over the seeds (42, the main run, and SEEDS) of the end-to-end row's AP@0.5,
    its recovery and its own share."""
    from latcoop.evaluation.recovery import by_latency, share

    reference = by_latency(rows, "disconet", "ap@0.5")
    runs = [("disconet_bev_flow_e2e", rows)] + [(f"disconet_bev_flow_e2e_s{s}", seed_rows) for s in SEEDS]
    lines = ["| tau | AP@0.5 | recovery | own share |", "|---:|---|---|---|"]
    for tau in taus:
        ap, rec, own = [], [], []
        for name, source in runs:
            value = by_latency(source, name, "ap@0.5").get(float(tau))
            twin = by_latency(source, name + "_bypassed", "ap@0.5")
            if value is None:
                continue
            ap.append(value)
            rec.append(share(value, reference, float(tau)))
            own.append(share(value, twin, float(tau)))

        def spread(values: list, scale: float = 1.0, unit: str = "") -> str:
            values = [v * scale for v in values if v is not None]
            if not values:
                return ""
            return f"{sum(values) / len(values):.1f}{unit} ({min(values):.1f}-{max(values):.1f})"

        lines.append(f"| {tau} | {spread(ap)} | {spread(rec, 100, ' %')} | {spread(own, 100, ' %')} |")
    return (f"Seeds of the end-to-end stage ({', '.join(map(str, (42, *SEEDS)))}; the same stage-1 estimator), "
            "mean (min-max):\n\n" + "\n".join(lines) + "\n\n")

