"""Knowledge distillation: an early-fusion checkpoint supervises an intermediate fuser's fused map."""

from __future__ import annotations

import pytest
from helpers import compose_config

from latcoop.cli.main import main
from latcoop.core.errors import ConfigError
from latcoop.run.build import build_datamodule, build_model

QUICK = ["data=random", "data.grid.cell=2.0", "logger=none", "trainer.max_epochs=1", "trainer.limit_train_batches=1",
         "trainer.limit_val_batches=1", "test_after_fit=false"]


@pytest.fixture
def teacher_checkpoint(isolated_runs):
    assert main(["fit", *QUICK, "fuser=early", f"hydra.run.dir={isolated_runs}/teacher"]) == 0
    return isolated_runs / "teacher" / "checkpoints" / "last.ckpt"


def test_student_gets_a_distillation_loss_with_gradients(teacher_checkpoint, tmp_path):
    cfg = compose_config(["data=random", "data.grid.cell=2.0", "fuser=disconet", f"model.teacher={teacher_checkpoint}"], tmp_path)
    student = build_model(cfg).train()
    batch = next(iter(build_datamodule(cfg).train_dataloader()))
    losses = student._losses(batch, student(batch))
    assert losses["distill"] > 0
    losses["distill"].backward()
    assert all(p.grad is not None for p in student.fuser.parameters())
    # the teacher is frozen and not part of the student's weights
    assert {k.split(".", 1)[0] for k in student.state_dict()} <= {"encoder", "compensator", "fuser", "head"}
    assert all(not p.requires_grad for p in student.objective.distillation.teacher.parameters())


def test_teacher_must_be_early_fusion(isolated_runs, tmp_path):
    assert main(["fit", *QUICK, "fuser=mean", f"hydra.run.dir={isolated_runs}/notteacher"]) == 0
    ckpt = isolated_runs / "notteacher" / "checkpoints" / "last.ckpt"
    cfg = compose_config(["data=random", "data.grid.cell=2.0", f"model.teacher={ckpt}"], tmp_path)
    student = build_model(cfg).train()
    batch = next(iter(build_datamodule(cfg).train_dataloader()))
    with pytest.raises(ConfigError, match="early-fusion"):
        student._losses(batch, student(batch))


def test_channel_mismatch_fails_at_construction(tmp_path):
    cfg = compose_config(["data=random", "fuser.channels=16"], tmp_path)
    with pytest.raises(ConfigError, match="expects 16 feature channels but encoder .* produces"):
        build_model(cfg)
