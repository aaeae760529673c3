"""Careless input through main(argv): each case exits 2 with one `latcoop: error:` line, no
traceback, and leaves no folder that looks like a finished run."""

from __future__ import annotations

from pathlib import Path

import pytest

from latcoop.cli.main import main

QUICK = ["data=random", "data.grid.cell=2.0", "logger=none", "trainer=debug"]

CASES = {
    "negative batch size": (["fit", *QUICK, "data.batch_size=-1"], "data.batch_size=-1"),
    "no history": (["fit", *QUICK, "data.history=0"], "data.history=0"),
    "seed not a number": (["fit", *QUICK, "seed=abc"], "seed='abc'"),
    "misspelt group": (["fit", *QUICK, "compensater=syncnet"], "compensater"),
    "compensator nobody uses": (["fit", *QUICK, "fuser=single", "compensator=syncnet"], "ignores the neighbours"),
    "test without checkpoint": (["test", *QUICK], "ckpt_path"),
    "checkpoint typo": (["test", *QUICK, "+ckpt=x.ckpt"], "ckpt_path"),
    "checkpoint key misspelt": (["test", *QUICK, "ckpt=x.ckpt"], "did you mean ckpt_path="),
    "misspelt trainer key": (["fit", *QUICK, "trainer.max_epoch=1"], "did you mean trainer.max_epochs="),
    "misspelt key in a sweep": (["fit", "-m", *QUICK, "fuser=mean,max", "model.lrr=0.1"], "did you mean model.lr="),
    "misspelt data key": (["data", "generate", "data=tiny", "data.frams=3"], "data.frams"),
    "picture where nothing can be written": (["data", "show", "data=tiny", "out=/proc/x/y.png"], "/proc/x"),
    "unknown data action": (["data", "draw"], "generate|show|stats|check"),
    "report of a missing folder": (["report", "/nonexistent/runs"], "/nonexistent/runs"),
    "report into a folder that cannot be written": (["report", "tests", "out=/proc/latcoop-report"], "out=/proc/latcoop-report cannot be written"),
    # pose error (standard deviations with their unit in the key)
    "negative pose std": (["fit", *QUICK, "pose_error=gaussian", "pose_error.std_x_m=-0.5"],
                          "pose_error.std_x_m=-0.5 is not a standard deviation in metres"),
    "negative yaw std": (["fit", *QUICK, "pose_error=drift", "pose_error.std_yaw_deg=-1"],
                         "pose_error.std_yaw_deg=-1 is not a standard deviation in degrees"),
    "zero time constant": (["fit", *QUICK, "pose_error=drift", "pose_error.time_constant_s=0"],
                           "pose_error.time_constant_s=0 is not a time constant in seconds"),
    "pose unit misspelt": (["fit", *QUICK, "pose_error=gaussian", "pose_error.std_x_cm=20"], "did you mean pose_error.std_x_m="),
    "unknown pose error": (["fit", *QUICK, "pose_error=gauss"], "Did you mean 'gaussian'?"),
    "pose error on data without poses": (["fit", *QUICK, "pose_error=gaussian"], "data=random does not model pose error"),
    # message size and the bandwidth channel
    "zero link rate": (["fit", *QUICK, "channel=bandwidth", "channel.rate_mbit_s=0"], "channel.rate_mbit_s=0 must be a positive number"),
    "negative link rate": (["fit", *QUICK, "channel=bandwidth", "channel.rate_mbit_s=-1.5"],
                           "channel.rate_mbit_s=-1.5 must be a positive number"),
    "unknown precision": (["fit", *QUICK, "encoder.precision=int4"], "encoder.precision='int4' is not a message precision"),
    "weights in half precision": (["fit", *QUICK, "trainer.precision=bf16-true"], "Use trainer.precision=bf16-mixed"),
    "rate unit misspelt": (["fit", *QUICK, "channel=bandwidth", "channel.rate_mbps=10"], "did you mean channel.rate_mbit_s="),
    # a frozen part must come from a trained detector, not stay at its random initial weights
    "two-stage without its detector": (["fit", *QUICK, "compensator=syncnet", "model=two_stage"],
                                       "model.freeze=[encoder, fuser, head] freezes parts that nothing loads"),
    "frozen encoder without a checkpoint": (["fit", *QUICK, "model.freeze=[encoder]"], "model.init_from is not set"),
    "detector checkpoint missing": (["fit", *QUICK, "model.init_from=/nonexistent/last.ckpt"],
                                    "Checkpoint not found: /nonexistent/last.ckpt. Pass model.init_from="),
    "teacher checkpoint missing": (["fit", *QUICK, "model.teacher=/nonexistent/last.ckpt"],
                                   "Checkpoint not found: /nonexistent/last.ckpt. Pass model.teacher="),
    # switches and the latency block (issue 50): these ran with another meaning than the one typed
    "untrained=no": (["test", *QUICK, "untrained=no"], "untrained='no': use untrained=true or untrained=false"),
    "test_after_fit misspelt": (["fit", *QUICK, "test_after_fit=flase"], "test_after_fit='flase'"),
    "negative largest latency": (["fit", *QUICK, "latency.max_tau=-1"], "latency.max_tau=-1"),
    "zero frame period": (["fit", *QUICK, "latency.frame_s=0"], "latency.frame_s=0"),
    "learning rate nan": (["fit", *QUICK, "model.lr=nan"], "model.lr=nan: it must be a positive number"),
    # latcoop config makes the checks fit makes (it printed Hydra's raw block, or the config as typed)
    "config with a misspelt key": (["config", "trainer.max_epoch=1"], "did you mean trainer.max_epochs="),
    "config with a misspelt group": (["config", "compensater=syncnet"], "did you mean compensator="),
    "config with a switch that is not a boolean": (["config", "untrained=maybe"], "untrained='maybe'"),
    "config with a component boolean that is not one": (["config", "compensator=bev_flow", "compensator.ego=no"],
                                                          "compensator.ego='no' (str) does not fit the expected type bool"),
    "a pose error beyond any pose": (["fit", *QUICK, "pose_error=gaussian", "pose_error.std_x_m=1e308"],
                                     "pose_error.std_x_m=1e+308 is not a standard deviation in metres"),
    "an unknown precision": (["fit", *QUICK, "trainer.precision=int4"], "trainer.precision='int4' (str) does not fit the expected type one of"),
    "a picture of an unknown format": (["data", "show", "data=tiny", "out=scene.xyz"], "out=scene.xyz: a picture is written as .png"),
    "an AP the checkpoint monitors but nothing computes": (["fit", *QUICK, "metric.iou_thresholds=[0.3,0.7]"],
                                                           "monitors val/ap@0.5, but metric.iou_thresholds=[0.3, 0.7] does not compute it"),
    "a key of another channel": (["fit", *QUICK, "channel.tau=5"], "it belongs to channel=fixed: add channel=fixed to the command"),
    "a nan argument": (["fit", *QUICK, "compensator=bev_flow", "compensator.max_flow=nan"], "compensator.max_flow=nan is not a number"),
    "negative learning rate": (["fit", *QUICK, "model.lr=-1"], "model.lr=-1: it must be a positive number"),
    "zero grid cell": (["fit", "data=tiny", "data.grid.cell=0", "logger=none", "trainer=debug"], "data.grid.cell=0: it must be a positive"),
    "a misspelt group added with +": (["fit", *QUICK, "+chanel.tau=5"], "adds 'chanel', which nothing reads"),
    "channel state probability": (["fit", "data=tiny", "logger=none", "trainer=debug", "channel=gilbert_elliott", "channel.p_good_to_bad=1.5"],
                                  "channel.p_good_to_bad=1.5 must be a probability in [0, 1]"),
    "channel with memory on data without links": (["fit", *QUICK, "channel=gilbert_elliott"], "needs each sample's scene, frame and agents"),
    "latency that is not a number": (["fit", *QUICK, "channel=per_link", "channel.taus=[1,nan]"],
                                     "channel.taus[1]=nan must be a non-negative whole number of frames"),
    "streaming data without scenes": (["stream", *QUICK, "untrained=true"], "latcoop stream plays the scenes of a synthetic world"),
    "evaluating no batch": (["predict", *QUICK, "untrained=true", "trainer.limit_predict_batches=0"],
                            "trainer.limit_predict_batches=0 predicts no batch at all"),
    # the compensator-bypass switch is for evaluation only
    "fit with the compensator bypassed": (["fit", *QUICK, "compensator=bev_flow", "model.bypass_compensator=true"],
                                          "model.bypass_compensator=true is for evaluating a checkpoint"),
}


def _check(argv, expected, capsys, runs: Path) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.startswith("latcoop: error:")]
    assert len(lines) == 1 and expected in lines[0], err
    assert "Traceback" not in err
    assert not list(runs.rglob("results.json")) and not list(runs.rglob("config.yaml"))


@pytest.mark.parametrize("case", CASES)
def test_bad_input_is_one_line(case, capsys, isolated_runs):
    argv, expected = CASES[case]
    _check(argv, expected, capsys, isolated_runs)


def test_a_checkpoint_of_another_architecture_is_one_line(capsys, isolated_runs, tmp_path):
    assert main(["fit", *QUICK, "fuser=mean", f"hydra.run.dir={tmp_path / 'trained'}"]) == 0
    ckpt = tmp_path / "trained" / "checkpoints" / "last.ckpt"
    assert ckpt.is_file()
    _check(["test", *QUICK, f"ckpt_path={ckpt}", "fuser=v2vnet"], "does not fit the model", capsys, isolated_runs)


def test_freezing_a_part_the_checkpoint_lacks_is_one_line(capsys, isolated_runs, tmp_path):
    """A detector trained with the parameterless mean fuser holds no DiscoNet fuser to freeze."""
    assert main(["fit", *QUICK, "fuser=mean", f"hydra.run.dir={tmp_path / 'trained'}"]) == 0
    ckpt = tmp_path / "trained" / "checkpoints" / "last.ckpt"
    fit = ["fit", *QUICK, "fuser=disconet", f"model.init_from={ckpt}"]
    _check([*fit, "model.freeze=[encoder,fuser,head]"], f"freezes fuser, which model.init_from={ckpt} does not hold",
           capsys, isolated_runs)
    assert main([*fit, "model.freeze=[encoder,head]", f"hydra.run.dir={tmp_path / 'stage2'}"]) == 0


def test_a_key_of_the_checkpoints_own_component_says_how_to_set_it(capsys, isolated_runs, tmp_path):
    """Evaluating a FASE run, `compensator.fuse_attention=false` alone names a key of FASE, which
    the default compensator this command line composes lacks: one line says to name the group too,
    and that command runs (a misspelt key still fails as one)."""
    assert main(["fit", *QUICK, "fuser=disconet", "compensator=fase", "compensator.hidden=4",
                 f"hydra.run.dir={tmp_path / 'trained'}"]) == 0
    ckpt = tmp_path / "trained" / "checkpoints" / "last.ckpt"
    test = ["test", *QUICK, f"ckpt_path={ckpt}", "trainer.limit_test_batches=1"]
    _check([*test, "compensator.fuse_attention=false"],
           "Name the group as well: compensator=fase compensator.fuse_attention=false compensator.hidden=4", capsys, isolated_runs)
    _check([*test, "compensator.fuse_atention=false"], "is not a config key", capsys, isolated_runs)
    assert main([*test, "compensator=fase", "compensator.fuse_attention=false", "compensator.hidden=4",
                 f"hydra.run.dir={tmp_path / 'tested'}"]) == 0


def test_a_runs_folder_that_cannot_be_written_is_one_line(capsys, tmp_path, monkeypatch):
    blocked = tmp_path / "file"
    blocked.write_text("a file where the runs folder should be")  # unwritable even for root
    monkeypatch.setenv("LATCOOP_RUNS", str(blocked / "runs"))
    assert main(["fit", *QUICK]) == 2
    err = capsys.readouterr().err
    assert "cannot be created" in err and "LATCOOP_RUNS" in err and "Traceback" not in err


def test_ctrl_c_during_data_generate_is_one_line(capsys, monkeypatch):
    from latcoop.cli import data_commands
    def interrupted(cfg_data):
        raise KeyboardInterrupt

    monkeypatch.setattr(data_commands, "generate", interrupted)
    assert main(["data", "generate", "data=tiny"]) == 130
    err = capsys.readouterr().err
    assert err.strip().startswith("latcoop: error: interrupted") and "Traceback" not in err


def test_a_finished_run_is_never_reused_or_resumed(capsys, isolated_runs, tmp_path):
    """hydra.run.dir= of a finished run would mix a second run into it, and resume= would rewrite
    its results.json and last.ckpt: both are one line, and the finished run stays as it was."""
    run = tmp_path / "finished"
    assert main(["fit", *QUICK, "fuser=mean", f"hydra.run.dir={run}"]) == 0
    before = {p.name: p.stat().st_mtime_ns for p in run.rglob("*") if p.is_file()}
    _check(["fit", *QUICK, "fuser=mean", f"hydra.run.dir={run}"], "holds a finished run", capsys, isolated_runs)
    _check(["test", *QUICK, f"ckpt_path={run}/checkpoints/last.ckpt", f"hydra.run.dir={run}"], "holds a finished run",
           capsys, isolated_runs)
    _check(["fit", *QUICK, "fuser=mean", f"resume={run}"], "is a finished run", capsys, isolated_runs)
    assert {p.name: p.stat().st_mtime_ns for p in run.rglob("*") if p.is_file()} == before


def test_ctrl_c_during_fit_says_so_and_exits_130(capsys, isolated_runs, monkeypatch):
    """Lightning catches the interrupt, shuts down and exits 1 without a word; latcoop says what
    happened in one line and exits 130, as for any Ctrl-C."""
    from latcoop.model.detector import CollaborativeDetector

    def interrupted(self, batch, batch_idx):
        raise KeyboardInterrupt

    monkeypatch.setattr(CollaborativeDetector, "training_step", interrupted)
    assert main(["fit", *QUICK]) == 130
    err = capsys.readouterr().err
    assert "latcoop: error: interrupted (Ctrl-C)" in err and "Traceback" not in err


def test_a_resume_refuses_overrides_it_cannot_apply(capsys, isolated_runs, tmp_path):
    """A resumed run restores model, optimiser and data order from its checkpoint: `model.lr=` or
    `seed=` would be recorded and not applied, so they are refused; a longer training is not."""
    run = tmp_path / "interrupted"
    assert main(["fit", *QUICK, "fuser=mean", f"hydra.run.dir={run}"]) == 0
    (run / "results.json").unlink()  # as a run killed before its end leaves it
    _check(["fit", *QUICK, "fuser=mean", "model.lr=0.5", "seed=999", f"resume={run}"],
           "model.lr=0.5 seed=999 would not apply to the resumed run", capsys, isolated_runs)
    assert main(["fit", *QUICK, "fuser=mean", "trainer.max_epochs=2", f"resume={run}"]) == 0


def test_a_failed_point_of_a_multirun_leaves_no_folder(capsys, isolated_runs):
    """channel.tau=1,-3: the good point's run stays; the bad one is one line and leaves nothing."""
    assert main(["fit", "-m", *QUICK, "channel=fixed", "channel.tau=1,-3"]) == 2
    err = capsys.readouterr().err
    assert "latcoop: error: channel.tau=-3" in err and "Traceback" not in err
    points = sorted(p.name.split("_")[0] for p in isolated_runs.rglob("*channel.tau=*") if p.is_dir())
    assert points == ["0"] and len(list(isolated_runs.rglob("results.json"))) == 1


def test_a_scene_file_that_is_a_folder_is_one_line(capsys, tmp_path):

    assert main(["data", "generate", "data=tiny", f"data.cache_dir={tmp_path}"]) == 0
    scene = sorted(tmp_path.rglob("test-*.npz"))[0]
    scene.unlink()
    scene.mkdir()
    assert main(["data", "generate", "data=tiny", f"data.cache_dir={tmp_path}"]) == 2
    err = capsys.readouterr().err
    assert f"latcoop: error: The scene cache path '{scene}' is a folder" in err and "Traceback" not in err


def test_no_home_and_no_cache_setting_is_one_line(capsys, monkeypatch):
    monkeypatch.delenv("HOME", raising=False)
    monkeypatch.delenv("LATCOOP_CACHE", raising=False)
    assert main(["data", "generate", "data=tiny"]) == 2
    err = capsys.readouterr().err
    assert "latcoop: error: HOME is not set" in err and "LATCOOP_CACHE" in err


def test_garbage_in_a_checkpoint_is_called_corrupt(capsys, isolated_runs, tmp_path):
    """Random bytes after a pickle header: corrupt, not "could run code"."""
    ckpt = tmp_path / "noise.ckpt"
    ckpt.write_bytes(b"\x80\x02" + bytes(range(256)) * 8)
    _check(["test", *QUICK, f"ckpt_path={ckpt}"], "it is corrupt or not a checkpoint", capsys, isolated_runs)
    assert "could run code" not in capsys.readouterr().err


def test_a_checkpoint_on_data_with_another_grid_names_the_grid(capsys, isolated_runs, tmp_path):
    assert main(["fit", *QUICK, f"hydra.run.dir={tmp_path / 'trained'}"]) == 0
    ckpt = tmp_path / "trained" / "checkpoints" / "last.ckpt"
    _check(["test", "data=tiny", "logger=none", f"ckpt_path={ckpt}"],
           "data=tiny gives other grids than checkpoint", capsys, isolated_runs)


def test_report_only_of_an_empty_folder_is_one_line_before_any_work(capsys, tmp_path):
    from latcoop.bench.benchmark import main as benchmark

    out = tmp_path / "out"
    assert benchmark(["--preset", "quick", "--report-only", "--runs", str(tmp_path / "none"), "--out", str(out)]) == 2
    assert "--report-only found no finished step" in capsys.readouterr().err and not out.exists()


def test_data_progress_prints_once_after_a_hydra_job(capsys, isolated_runs, tmp_path, monkeypatch):
    """A Hydra job leaves root logging handlers in the process (in a test session, bound to a
    capture stream that is closed later); `latcoop data`'s progress goes to its own handler only,
    so it prints once and never meets a stale stream."""
    import itertools

    from latcoop.data import progress

    assert main(["fit", *QUICK]) == 0
    monkeypatch.setattr(progress.time, "perf_counter", itertools.count(0, 5).__next__)  # every call "takes" 5 s
    capsys.readouterr()
    assert main(["data", "generate", "data=tiny", f"data.cache_dir={tmp_path / 'cache'}"]) == 0
    captured = capsys.readouterr()
    lines = [line for line in (captured.out + captured.err).splitlines() if "scenes world-" in line and "/4" in line]
    assert lines and len(lines) == len({line.split("scenes", 1)[1] for line in lines}), lines
