"""`make benchmark-timing`'s plan: window tests of the benchmark's training runs on the world with
random sensor phases at real delays of 0-500 ms, and on the synchronised world with the same ego
frames; --print runs nothing."""

from pathlib import Path

from latcoop.bench import serial, timing


def test_every_row_is_tested_at_its_delays_and_synchronised(tmp_path):
    plan = timing.steps(tmp_path)
    folders = [Path(step[-1].split("=", 1)[1]) for step in plan]
    assert len(set(folders)) == len(plan) == sum(1 + len(delays) for _, _, delays in timing.ROWS.values())
    assert all(f.parent == tmp_path / "timing" for f in folders)
    by_name = {f.name: step for f, step in zip(folders, plan, strict=True)}
    hundred = by_name["disconet-phases-100ms"]
    assert hundred[0] == "test" and "channel.tau=0.5" in hundred and "channel.continuous=true" in hundred
    assert "data.timing.phase=random" in hundred
    synchronised = by_name["disconet-synchronised"]
    # a phased world's samples start 2 frames later: the synchronised rows test the same ego frames
    assert "data.max_tau=12" in synchronised and not any(s.startswith("data.timing") for s in synchronised)
    assert "model.bypass_compensator=true" in by_name["disconet_bev_flow_e2e_bypassed-phases-0ms"]


def test_print_runs_nothing(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(serial, "run_plan", lambda *a, **k: (_ for _ in ()).throw(AssertionError("ran")))
    assert timing.main(["--runs", str(tmp_path), "--print"]) == 0
    assert len(capsys.readouterr().out.splitlines()) == len(timing.steps(tmp_path))
