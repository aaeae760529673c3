"""model.init_from (the two-stage recipe's warm start) says what it loaded and what it skipped."""

from __future__ import annotations

import pytest
import torch
from helpers import compose_config

from latcoop.core.errors import ConfigError
from latcoop.run.build import build_model


def test_init_from_another_architecture_says_what_it_skipped(tmp_path, caplog):
    import logging

    base = ["data=random", "data.grid.cell=2.0", "fuser=disconet"]
    other = build_model(compose_config([*base, "encoder.widths=[8,24]"], tmp_path))
    path = tmp_path / "other.ckpt"
    torch.save({"state_dict": other.state_dict(), "hyper_parameters": {}}, path)
    with caplog.at_level(logging.INFO, logger="latcoop"):
        build_model(compose_config([*base, "compensator=syncnet", f"model.init_from={path}"], tmp_path))
    (record,) = [r for r in caplog.records if "model.init_from" in r.getMessage()]
    assert record.levelno == logging.WARNING and "another shape were skipped" in record.getMessage()
    assert "fresh: " in record.getMessage() and "compensator" in record.getMessage()


def test_init_lr_scale_slows_only_the_loaded_parts(tmp_path):
    """End-to-end stage 2: the loaded detector fine-tunes at lr x init_lr_scale, the fresh
    compensator at lr; frozen parts are in no group."""
    base = ["data=random", "data.grid.cell=2.0", "fuser=disconet"]
    detector = build_model(compose_config(base, tmp_path))
    path = tmp_path / "detector.ckpt"
    torch.save({"state_dict": detector.state_dict(), "hyper_parameters": {}}, path)
    model = build_model(compose_config(
        [*base, "compensator=syncnet", f"model.init_from={path}", "model.freeze=[encoder]",
         "model.init_lr_scale=0.1", "model.lr=0.001"], tmp_path))
    groups = model.configure_optimizers().param_groups
    by_lr = {round(g["lr"], 6): {id(p) for p in g["params"]} for g in groups}

    def ids(part: str) -> set[int]:
        return {id(p) for p in getattr(model, part).parameters()}

    assert by_lr[0.001] == ids("compensator")
    assert by_lr[0.0001] == ids("fuser") | ids("head")
    assert not ids("encoder") & set().union(*by_lr.values())


def test_init_lr_scale_must_be_positive(tmp_path):
    with pytest.raises(ConfigError, match="init_lr_scale"):
        build_model(compose_config(["data=random", "model.init_lr_scale=0"], tmp_path))


def test_init_from_needs_the_loader_build_model_injects(tmp_path):
    """The detector loads no checkpoint itself: built by hand, without latcoop.run.build's loader, it says so."""
    from latcoop.model.detector import CollaborativeDetector

    model = build_model(compose_config(["data=random", "data.grid.cell=2.0"], tmp_path))
    parts = {p: getattr(model, p) for p in ("encoder", "compensator", "fuser", "head")}
    with pytest.raises(ConfigError, match="init_from=x.ckpt needs a checkpoint loader"):
        CollaborativeDetector(**parts, init_from="x.ckpt")


def test_a_two_stage_checkpoint_is_evaluated_without_the_file_it_started_from(tmp_path):
    """Every tensor of a two-stage run is in its own checkpoint: testing it must not reload (and
    so need) the stage-1 checkpoint named by model.init_from, which may since have moved."""
    import shutil

    from helpers import TINY_FIT

    from latcoop.cli.main import main

    assert main(["fit", *TINY_FIT, f"hydra.run.dir={tmp_path}/stage1"]) == 0
    stage1 = tmp_path / "stage1" / "checkpoints" / "last.ckpt"
    assert main(["fit", *TINY_FIT, "method=disconet_syncnet", "model=two_stage", f"model.init_from={stage1}",
                 "channel=exponential", f"hydra.run.dir={tmp_path}/stage2"]) == 0
    shutil.rmtree(tmp_path / "stage1")
    assert main(["test", f"ckpt_path={tmp_path}/stage2/checkpoints/last.ckpt", "logger=none", "channel=fixed",
                 "channel.tau=2", "trainer.limit_test_batches=1", f"hydra.run.dir={tmp_path}/test"]) == 0
