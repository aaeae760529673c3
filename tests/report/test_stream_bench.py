"""`make benchmark-stream`'s plan: one `latcoop stream` per row, each into its own folder under
<runs>/stream, from the benchmark's training runs; --print runs nothing."""

from pathlib import Path

from latcoop.bench import serial, stream


def test_every_step_streams_a_training_run_into_its_own_folder(tmp_path):
    plan = stream.steps(tmp_path)
    folders = [Path(step[-1].split("=", 1)[1]) for step in plan]
    assert len(set(folders)) == len(plan) == len(stream.STREAMS)
    assert all(f.parent == tmp_path / "stream" for f in folders)
    for step in plan:
        assert step[0] == "stream" and step[1].startswith(f"ckpt_path={tmp_path / 'train'}")


def test_print_runs_nothing(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(serial, "run_plan", lambda *a, **k: (_ for _ in ()).throw(AssertionError("ran")))
    assert stream.main(["--runs", str(tmp_path), "--print"]) == 0
    assert len(capsys.readouterr().out.splitlines()) == len(stream.STREAMS)
