"""The benchmark's step plan: every step composes as a real config, dependencies come first, and
finished steps are recognised for reuse."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from hydra import compose, initialize_config_module
from hydra.core.global_hydra import GlobalHydra

from latcoop.bench.benchmark import steps
from latcoop.bench.presets import PRESETS, Preset
from latcoop.bench.runner import finished, recorded_wall, step_threads, sweep_jobs
from latcoop.core.searchpath import register_search_path


def _composable(args: list[str]) -> tuple[str, ...]:
    """A step's overrides as one composable point: no task word, no -m, no hydra keys, first sweep value."""
    overrides = [a for a in args[1:] if a != "-m" and not a.startswith("hydra.")]
    return tuple(o.split(",")[0] if "=" in o and "[" not in o else o for o in overrides)


def test_every_step_of_every_preset_composes(tmp_path):
    # Composing is slow: each distinct set of group choices and key names once (values vary freely)
    points = {}
    for preset in PRESETS.values():
        for step, args in steps(preset, tmp_path, tmp_path / "eval"):
            shape = tuple(o.split("=")[0] if "." in o.split("=")[0] else o for o in _composable(args))
            points.setdefault(shape, (step, args))
    register_search_path()
    GlobalHydra.instance().clear()
    with initialize_config_module("latcoop.conf", version_base="1.3"):
        for step, args in points.values():
            cfg = compose("config", overrides=list(_composable(args)))
            method = next((a.split("=", 1)[1] for a in args if a.startswith("method=")), None)
            if method in ("single", "early", "late", "disconet", "v2vnet", "attention"):
                assert cfg.fuser.name == method, step
            if method and method.startswith("disconet_"):  # a compensator on top of DiscoNet
                assert (cfg.fuser.name, cfg.compensator.name) == ("disconet", method.split("_", 1)[1]), step


def test_fusers_preset_trains_the_teacher_before_the_distilled_disconet(tmp_path):
    plan = dict(steps(PRESETS["fusers"], tmp_path, tmp_path / "eval"))
    names = list(plan)
    assert {"train-early", "train-v2vnet", "train-attention", "train-disconet_kd"} <= set(names)
    assert names.index("train-early") < names.index("train-disconet_kd")
    teacher = tmp_path / "train" / "early" / "checkpoints" / "last.ckpt"
    assert f"model.teacher={teacher}" in plan["train-disconet_kd"]
    sweep = plan["test-disconet_kd"]
    assert f"ckpt_path={tmp_path / 'train' / 'disconet_kd' / 'checkpoints' / 'last.ckpt'}" in sweep
    assert "channel.tau=0" in sweep


def test_distillation_needs_the_early_fusion_teacher(tmp_path):
    with pytest.raises(ValueError, match="early"):
        steps(Preset(detector=[], compensator=[], test=[], taus=[0], ablation_taus=[], compensators=[], distill=True),
              tmp_path, tmp_path / "eval")


def _job(sweep: Path, name: str, overrides: list[str], wall: float = 1.0) -> None:
    """One finished job of a ``latcoop test -m`` sweep as Hydra and latcoop leave it."""
    (sweep / name / ".hydra").mkdir(parents=True)
    (sweep / name / ".hydra" / "overrides.yaml").write_text("".join(f"- {o}\n" for o in [*overrides, "task=test"]))
    (sweep / name / "results.json").write_text(json.dumps({"wall_s": wall}))


def test_finished_steps_are_recognised(tmp_path):
    fit = ["fit", "method=single", f"hydra.run.dir={tmp_path / 'train'}"]
    sweep = ["test", "-m", "channel=fixed", "channel.tau=0,5", f"hydra.sweep.dir={tmp_path / 'eval'}"]
    assert not finished(fit) and not finished(sweep)
    (tmp_path / "train").mkdir()
    (tmp_path / "train" / "results.json").write_text(json.dumps({"wall_s": 1.0}))
    _job(tmp_path / "eval", "0_channel.tau=0", ["channel=fixed", "channel.tau=0"])
    assert finished(fit)
    assert not finished(sweep)  # one of two latencies done: the sweep runs again
    _job(tmp_path / "eval", "1_channel.tau=5", ["channel=fixed", "channel.tau=5"], wall=2.0)
    assert finished(sweep) and recorded_wall(sweep) == 3.0 and recorded_wall(fit) == 1.0


def test_a_sweep_split_in_two_commands_over_one_folder_is_finished_by_its_own_jobs(tmp_path):
    evaluate = tmp_path / "eval"
    first = ["test", "-m", "ckpt_path=/c.ckpt", "channel=fixed", "channel.tau=5,10", f"hydra.sweep.dir={evaluate}"]
    rest = [*first[:4], "channel.tau=0,1,3,7", first[5]]
    _job(evaluate, "0_channel.tau=5", ["ckpt_path=/c.ckpt", "channel=fixed", "channel.tau=5"], wall=5.0)
    _job(evaluate, "1_channel.tau=10", ["ckpt_path=/c.ckpt", "channel=fixed", "channel.tau=10"], wall=10.0)
    # four results in the folder, as many as the rest sweeps, yet none of them is one of its points
    _job(evaluate, "9_channel.tau=0,other", ["ckpt_path=/other.ckpt", "channel=fixed", "channel.tau=0"])
    _job(evaluate, "8_channel.tau=1,other", ["ckpt_path=/c.ckpt", "channel=fixed", "channel.tau=1", "seed=43"])
    (evaluate / "7_no_record").mkdir()
    (evaluate / "7_no_record" / "results.json").write_text("{}")  # no .hydra record: not a job of this sweep
    assert finished(first) and recorded_wall(first) == 15.0
    assert not finished(rest)
    for job, tau in enumerate((0, 1, 3, 7)):
        _job(evaluate, f"{job}_channel.tau={tau}", ["ckpt_path=/c.ckpt", "channel=fixed", f"channel.tau={tau}"])
    assert finished(rest) and finished(first)


def test_a_sweep_is_the_product_of_its_swept_keys_and_a_bracketed_list_is_one_value(tmp_path):
    step = ["test", "-m", "model.oracle=0.25,0.5", "channel.tau=1,5", "encoder.widths=[8,16,32]", "tag='a,b'",
            f"hydra.sweep.dir={tmp_path}"]
    points = sweep_jobs(step)
    assert len(points) == 4 and all(job is None for job in points.values())
    assert frozenset(["model.oracle=0.5", "channel.tau=1", "encoder.widths=[8,16,32]", "tag='a,b'"]) in points
    assert sweep_jobs(["test", "channel.tau=1"]) is None and not finished(["test", "channel.tau=1"])  # no sweep folder
    # values as Hydra's sweeper writes them into each job's record
    rates = sweep_jobs(["test", "-m", "channel.rate_mbit_s=0.5,1e-3", f"hydra.sweep.dir={tmp_path}"])
    assert set(rates) == {frozenset(["channel.rate_mbit_s=0.5"]), frozenset(["channel.rate_mbit_s=0.001"])}


def test_a_job_with_a_damaged_record_is_run_again(tmp_path):
    sweep = ["test", "-m", "channel.tau=0", f"hydra.sweep.dir={tmp_path}"]
    _job(tmp_path, "0_channel.tau=0", ["channel.tau=0"])
    assert finished(sweep)
    (tmp_path / "0_channel.tau=0" / ".hydra" / "overrides.yaml").write_text("- [unclosed\n")
    assert not finished(sweep)


def test_ddp_steps_get_one_core_per_process(monkeypatch):
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    monkeypatch.setattr(os, "cpu_count", lambda: 4)
    assert step_threads(["fit"], jobs=1) is None  # alone: torch's default
    assert step_threads(["fit"], jobs=2) == 2
    assert step_threads(["fit", "trainer=ddp_cpu"], jobs=1) == 2
    assert step_threads(["fit", "trainer=ddp_cpu", "trainer.devices=4"], jobs=1) == 1
    assert step_threads(["fit", "trainer=ddp_cpu"], jobs=4) == 1
    monkeypatch.setenv("OMP_NUM_THREADS", "3")
    assert step_threads(["fit", "trainer=ddp_cpu"], jobs=1) is None  # the caller's setting wins


def test_the_robustness_preset_sweeps_every_method_over_every_pose_error(tmp_path):
    preset = PRESETS["robustness"]
    plan = dict(steps(preset, tmp_path, tmp_path / "eval"))
    tests = {name: args for name, args in plan.items() if name.startswith("test-")}
    methods = ("single", "disconet", "late", "late_kalman", "disconet_syncnet")
    assert sorted(tests) == sorted(f"test-{m}-pose{s:g}" for m in methods for s in preset.pose_stds)
    assert "pose_error=none" in tests["test-late-pose0"]
    noisy = tests["test-disconet_syncnet-pose0.4"]
    assert {"pose_error=gaussian", "pose_error.std_x_m=0.4", "pose_error.std_y_m=0.4", "pose_error.std_yaw_deg=0.4",
            "channel.tau=0,5", "method=late_kalman"} - set(noisy) == {"method=late_kalman"}
    assert "method=late_kalman" in tests["test-late_kalman-pose0.6"]
    assert list(plan)[:3] == ["train-single", "train-disconet", "train-syncnet"]  # the full preset's, reused


def test_the_objects_plan_twins_every_end_to_end_row_and_keeps_its_folders_apart(tmp_path):
    """benchmark-objects: each end-to-end sweep has its bypassed twin (the same checkpoint), its seeds
    move the data order and the latency draws with the seed, and no training folder is one that
    another preset sharing the runs folder trains differently (make benchmark-e2e's disconet_e2e)."""
    objects = dict(steps(PRESETS["objects"], tmp_path, tmp_path / "eval"))
    e2e = dict(steps(PRESETS["e2e"], tmp_path, tmp_path / "eval-e2e"))
    for name, args in objects.items():
        if name.startswith("test-") and "e2e" in name and "bypassed" not in name and "disconet_e2e" not in name:
            base, _, variant = name[len("test-"):].partition("-")  # e.g. disconet_bev_flow_e2e, exponential
            twin = f"test-{base}_bypassed" + (f"-{variant}" if variant else "")
            assert twin in objects, name
            ckpt = lambda a: next(x for x in a if x.startswith("ckpt_path="))  # noqa: E731
            assert ckpt(objects[twin]) == ckpt(args) and "model.bypass_compensator=true" in objects[twin]
    for seed in (43, 44):
        fit = objects[f"train-bev_flow_e2e_s{seed}"]
        assert {f"seed={seed}", f"data.shuffle_seed={seed}", f"channel.seed={seed}"} <= set(fit)
    def trainings(plan: dict) -> dict:  # run folder -> the command that trains into it
        return {a[-1]: a for n, a in plan.items() if n.startswith("train-")}

    ours, theirs = trainings(objects), trainings(e2e)
    shared = ours.keys() & theirs.keys()
    assert shared, "the presets share make benchmark's DiscoNet"
    assert all(ours[folder] == theirs[folder] for folder in shared), [f for f in shared if ours[f] != theirs[f]]
    assert "test-disconet_syncnet_e2e_bypassed" in e2e
