"""A training killed mid-epoch (SIGKILL, no clean-up) resumes from its run folder's last checkpoint and
ends exactly where an uninterrupted run with the same seed ends."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from latcoop.cli.main import main

sys.path.insert(0, str(Path(__file__).parent))
from scaling_helpers import TINY, results  # noqa: E402

STEPS_PER_EPOCH = 3
KILL_AT_STEP = 4  # epoch 1, after its first batch: mid-epoch, and not the first epoch
ARGS = [
    *TINY,
    "trainer=cpu",
    "trainer.max_epochs=2",
    f"trainer.limit_train_batches={STEPS_PER_EPOCH}",
    "trainer.limit_val_batches=1",
    "+callbacks.model_checkpoint.every_n_train_steps=1",  # last.ckpt after every step
    "trainer.log_every_n_steps=1",
]


def checkpoint_step(path: Path) -> int:
    try:
        return int(torch.load(path, map_location="cpu", weights_only=False)["global_step"])
    except Exception:  # not written yet, or being replaced
        return -1


def start_and_kill(runs: Path) -> Path:
    """Run `latcoop fit` in a subprocess; SIGKILL it once its last.ckpt is at KILL_AT_STEP."""
    # One thread, like the test process (conftest): the same float reduction order on both sides.
    env = {**os.environ, "LATCOOP_RUNS": str(runs), "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "latcoop.cli.main", "fit", *ARGS], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 180
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            found = list(runs.glob("fit/*/checkpoints/last.ckpt"))
            if found and checkpoint_step(found[0]) >= KILL_AT_STEP:
                proc.send_signal(signal.SIGKILL)
                proc.wait(timeout=30)
                return found[0].parent.parent
            time.sleep(0.05)
    finally:
        if proc.poll() is None:
            proc.kill()
    pytest.fail(f"the training ended (rc={proc.returncode}) before step {KILL_AT_STEP}: {proc.stderr.read()[-2000:]}")


def test_killed_mid_epoch_resumes_to_the_uninterrupted_result(tmp_path, monkeypatch):
    killed = start_and_kill(tmp_path / "killed")
    step = checkpoint_step(killed / "checkpoints" / "last.ckpt")
    assert step % STEPS_PER_EPOCH != 0 and step < 2 * STEPS_PER_EPOCH, f"not killed mid-epoch (step {step})"
    assert not (killed / "results.json").exists()

    monkeypatch.setenv("LATCOOP_RUNS", str(tmp_path / "killed"))
    assert main(["fit", *ARGS, f"resume={killed}"]) == 0
    (resumed,) = results(tmp_path / "killed")
    assert resumed["folder"] == killed  # continued in its own run folder

    monkeypatch.setenv("LATCOOP_RUNS", str(tmp_path / "whole"))
    assert main(["fit", *ARGS]) == 0
    (whole,) = results(tmp_path / "whole")

    assert set(resumed["metrics"]) == set(whole["metrics"]) and "test/loss" in whole["metrics"]
    for key, value in whole["metrics"].items():
        assert resumed["metrics"][key] == pytest.approx(value, rel=1e-6, abs=1e-7), key
    final = [torch.load(f / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=False) for f in (killed, whole["folder"])]
    assert final[0]["global_step"] == final[1]["global_step"] == 2 * STEPS_PER_EPOCH
    for name, tensor in final[1]["state_dict"].items():
        # Bit for bit: the resumed run replays the same steps on the same data with the same threads.
        assert torch.equal(final[0]["state_dict"][name], tensor), name
    # The CSV log of the resumed folder holds the killed part and the resumed part, once each.
    import csv

    with (killed / "metrics.csv").open() as file:
        steps = [int(r["step"]) for r in csv.DictReader(file) if r.get("train/loss")]
    assert steps == list(range(2 * STEPS_PER_EPOCH))


def test_resume_without_a_checkpoint_is_one_clear_line(tmp_path, capsys):
    assert main(["fit", *ARGS, f"resume={tmp_path / 'nothing'}"]) == 2
    err = capsys.readouterr().err.strip()
    assert "last.ckpt does not exist" in err and len(err.splitlines()) == 1


def _fake_run(root: Path, name: str, overrides: list[str], mtime: float) -> Path:
    folder = root / "fit" / name
    (folder / ".hydra").mkdir(parents=True)
    (folder / ".hydra" / "overrides.yaml").write_text("".join(f"- {o}\n" for o in [*overrides, "task=fit"]))
    (folder / "checkpoints").mkdir()
    last = folder / "checkpoints" / "last.ckpt"
    last.write_bytes(b"")
    os.utime(last, (mtime, mtime))
    return folder


def test_resume_true_picks_the_newest_run_of_the_same_command_never_a_debug_check(tmp_path, capsys):
    from latcoop.core.errors import LatcoopError
    from latcoop.run.launch import resume_overrides

    real = _fake_run(tmp_path, "real", ["data=tiny", "trainer.max_epochs=3"], 1000.0)
    _fake_run(tmp_path, "debug", ["data=tiny", "trainer=debug"], 2000.0)  # newer, but another command
    _fake_run(tmp_path, "older", ["trainer.max_epochs=3", "data=tiny"], 500.0)
    out = resume_overrides("fit", [f"runs_dir={tmp_path}", "trainer.max_epochs=3", "data=tiny", "resume=true"], False)
    assert f"hydra.run.dir='{real.resolve()}'" in out
    assert f"resuming {real.resolve()} from" in capsys.readouterr().err  # says which folder, before Hydra starts
    with pytest.raises(LatcoopError, match="started with these options .*3 other fit runs"):
        resume_overrides("fit", [f"runs_dir={tmp_path}", "data=default", "resume=true"], False)


def test_ctrl_c_at_an_epoch_start_then_resume_keeps_every_lr_row(tmp_path, monkeypatch):
    """Interrupted at the first step of epoch 2 (its lr row already logged), resumed: metrics.csv
    holds the lr rows of an uninterrupted run, once each."""
    import csv

    from latcoop.model.detector import CollaborativeDetector

    args = [*TINY, "trainer=cpu", "trainer.max_epochs=2", "trainer.limit_val_batches=1", "trainer.log_every_n_steps=1"]

    def lr_steps(run: Path) -> list[str]:
        with (run / "metrics.csv").open() as file:
            return [r["step"] for r in csv.DictReader(file) if any(k.startswith("lr") and r[k] for k in r)]

    monkeypatch.setenv("LATCOOP_RUNS", str(tmp_path / "whole"))
    assert main(["fit", *args]) == 0
    original = CollaborativeDetector.training_step

    def interrupted(self, batch, batch_idx):
        if self.global_step == STEPS_PER_EPOCH:
            raise KeyboardInterrupt
        return original(self, batch, batch_idx)

    monkeypatch.setenv("LATCOOP_RUNS", str(tmp_path / "killed"))
    monkeypatch.setattr(CollaborativeDetector, "training_step", interrupted)
    assert main(["fit", *args]) == 130
    monkeypatch.setattr(CollaborativeDetector, "training_step", original)
    (run,) = (tmp_path / "killed").glob("fit/*")
    assert main(["fit", *args, f"resume={run}"]) == 0
    (whole,) = (tmp_path / "whole").glob("fit/*")
    assert lr_steps(run) == lr_steps(whole) == ["0", str(STEPS_PER_EPOCH)]
