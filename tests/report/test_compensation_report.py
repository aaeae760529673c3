"""research/probes/compensation_report.py: a round's plan runs through the benchmark's runner, its
copies of other rounds' sweeps made once, and every command reused once its outputs exist."""

from __future__ import annotations

import shlex

import pytest
from helpers import benchmark_script, compose_config
from omegaconf import OmegaConf

from latcoop.bench.benchmark import steps
from latcoop.bench.presets import PRESETS


@pytest.fixture(scope="module")
def report():
    return benchmark_script("compensation_report")


def test_run_copies_once_and_hands_the_latcoop_commands_to_the_runner(report, tmp_path, monkeypatch):
    source = tmp_path / "old" / "disconet"
    (source / "0_channel.tau=0").mkdir(parents=True)
    (source / "0_channel.tau=0" / "results.json").write_text("{}")
    target = tmp_path / "eval" / "disconet"
    plan = [
        ("train-x", "latcoop fit method=disconet 'model.lr_milestones=[12]' hydra.run.dir=/r/x"),
        ("test-disconet (round old's sweep, copied)", f"cp -r {source} {target}"),
        ("test-x (the target latencies)", "latcoop test -m ckpt_path=/r/x/checkpoints/last.ckpt channel.tau=5,10"),
    ]
    handed = []
    monkeypatch.setattr(report, "run_plan", lambda make_plan, logs, jobs: handed.append((make_plan(), logs, jobs)))
    report.run(plan, tmp_path / "logs", jobs=2)
    assert (target / "0_channel.tau=0" / "results.json").is_file()
    steps, logs, jobs = handed[0]
    assert logs == tmp_path / "logs" and jobs == 2
    # the shell's quotes are gone (the runner starts no shell), names are file names
    assert steps == [
        ("train-x", ["fit", "method=disconet", "model.lr_milestones=[12]", "hydra.run.dir=/r/x"]),
        ("test-x_the_target_latencies", ["test", "-m", "ckpt_path=/r/x/checkpoints/last.ckpt", "channel.tau=5,10"]),
    ]
    (target / "kept").write_text("")  # a second run leaves an existing copy as it is
    report.run(plan, tmp_path / "logs", jobs=1)
    assert (target / "kept").exists()
    gone = [("test-y (round old's sweep, copied)", f"cp -r {tmp_path / 'nowhere'} {tmp_path / 'eval' / 'y'}")]
    with pytest.raises(SystemExit, match="nowhere does not exist"):
        report.run(gone, tmp_path / "logs", jobs=1)


def test_every_rounds_commands_split_into_runner_steps(report, tmp_path):
    for round_name in report.ROUNDS:
        for name, command in report.commands(tmp_path, round_name):
            words = shlex.split(command)
            assert words[0] in ("latcoop", "cp"), (round_name, name)
            assert words[0] == "cp" or words[1] in ("fit", "test"), (round_name, name)


def test_seed_table_averages_each_compensator_over_its_seeds_at_the_latency(report):
    def row(method: str, tau: float, ap7: float, ap5: float, skill: float) -> dict:
        compensator, _, tag = method.partition(" ")  # "syncnet [seed43]": report.py's name of a tagged run
        return {"method": f"bev_unet/disconet+{compensator}/anchor{' ' + tag if tag else ''}", "latency": tau,
                "ap@0.7": ap7, "ap@0.5": ap5, "skill_moving": skill}

    rows = [
        row("syncnet", 5.0, 0.30, 0.60, 0.4), row("syncnet [seed44]", 5.0, 0.34, 0.58, 0.2),
        row("syncnet [seed43]", 5.0, 0.32, 0.62, 0.3), row("syncnet", 1.0, 0.9, 0.9, 0.9),  # another tau: left out
        row("ve", 5.0, 0.25, 0.50, 0.1), row("syncnet [notm_seed43]", 5.0, 0.36, 0.64, 0.5),
        row("syncnet [notm_seed42]", 5.0, 0.40, 0.60, 0.3),
    ]
    lines = report.seed_table(rows).splitlines()
    assert len(lines) == 5  # header, rule, syncnet, its variant, ve (no FASE run: no row)
    assert lines[3] == "| syncnet (notm) | 42, 43 | 40.0 / 36.0 | 38.0 (36.0-40.0) | 60.0 / 64.0 | 62.0 (60.0-64.0) | 0.400 |"
    lines.pop(3)
    # seeds in order; mean (32.0) and range of AP@0.7, of AP@0.5 (60.0), mean skill 0.3
    assert lines[2] == "| syncnet | 42, 43, 44 | 30.0 / 32.0 / 34.0 | 32.0 (30.0-34.0) | 60.0 / 62.0 / 58.0 | 60.0 (58.0-62.0) | 0.300 |"
    assert lines[3].startswith("| ve | 42 | 25.0 | 25.0 (25.0-25.0) |")


def test_table1_reads_the_benchmarks_runs_for_rows_b_e_f_and_the_tagged_runs_for_a_c_d(report):
    def row(method: str, tau: float, ap5: float, ap7: float, skill: float = float("nan")) -> dict:
        return {"method": method, "latency": tau, "ap@0.5": ap5, "ap@0.7": ap7, "skill_moving": skill}

    rows = [
        row("bev_unet/disconet+none/anchor", 1.0, 0.60, 0.30), row("bev_unet/disconet+none/anchor", 5.0, 0.50, 0.25),
        row("bev_unet/disconet+ve/anchor", 5.0, 0.55, 0.28, 0.4),  # row B (untagged VE), tau 1 missing
        row("bev_unet/disconet+ve/anchor [row_c]", 5.0, 0.56, 0.29, 0.5),  # row C: VE + time modulation
        row("bev_unet/disconet+ve/anchor [row_c]", 1.0, 0.61, 0.31, 0.2),
        row("bev_unet/disconet+syncnet/anchor [row_d]", 5.0, 0.57, 0.27, 0.45),
        row("bev_unet/disconet+ve/anchor [seed43]", 5.0, 0.99, 0.99, 0.99),  # another round's tag: no row
    ]
    lines = report.table1_table(rows).splitlines()
    assert [line.split(" | ")[0] for line in lines[2:]] == ["| -", "| A", "| B", "| C", "| D", "| E", "| F"]
    assert lines[2].endswith("| 60.0 | 50.0 | 30.0 | 25.0 |  |")  # DiscoNet: no skill
    assert lines[3].endswith("|  |  |  |  |  |")  # row A not run
    assert lines[4].endswith("|  | 55.0 |  | 28.0 | 0.40 |")
    assert lines[5].endswith("| 61.0 | 56.0 | 31.0 | 29.0 | 0.50 |")
    assert lines[6].endswith("|  | 57.0 |  | 27.0 | 0.45 |")
    assert lines[8].endswith("|  |  |  |  |  |")  # row F: the untagged SyncNet has no run here


@pytest.mark.parametrize(("benchmark_step", "round_step"), [
    ("train-syncnet_e2e", "train-syncnet_direct_extrap_e2e_1200_ddp"),
    ("train-disconet_e2e", "train-disconet_e2e_1200_ddp (the same fine-tuning, no compensator)"),
])
def test_the_e2e_benchmark_trains_round_ddp_longs_recipe(report, tmp_path, benchmark_step, round_step):
    """`make benchmark-e2e` (experiment=syncnet_e2e, and its fair baseline) composes exactly the configs
    round ddp_long trained its 62 % run and its baseline with."""
    round_words = shlex.split(dict(report.commands(tmp_path, "ddp_long"))[round_step])[2:]  # after `latcoop fit`
    init = next(w for w in round_words if w.startswith("model.init_from="))
    ours = dict(steps(PRESETS["e2e"], tmp_path, tmp_path / "eval"))[benchmark_step][1:]
    assert f"model.init_from={tmp_path / 'train' / 'disconet' / 'checkpoints' / 'last.ckpt'}" in ours

    def composed(overrides: list[str]) -> dict:
        overrides = [w for w in overrides if not w.startswith(("hydra.run.dir=", "model.init_from="))] + [init]
        cfg = OmegaConf.to_container(compose_config(overrides, tmp_path), resolve=True)
        cfg.pop("experiment", None)  # names the preset, nothing else
        return cfg

    assert composed(ours) == composed(round_words)
