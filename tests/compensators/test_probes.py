"""The probes under research/probes/ read a trained checkpoint's own validation split under a latency of
their choosing (``latcoop.run.build.checkpoint_validation``) and print what they measure."""

from __future__ import annotations

import pytest
from helpers import TINY_FIT, benchmark_script

from latcoop.cli.main import main
from latcoop.run.build import checkpoint_validation


@pytest.fixture(scope="module")
def syncnet(tmp_path_factory):
    root = tmp_path_factory.mktemp("probes")
    assert main(["fit", *TINY_FIT, "method=disconet_syncnet", "channel=exponential", f"hydra.run.dir={root}"]) == 0
    return str(root / "checkpoints" / "last.ckpt")


def test_checkpoint_validation_gives_the_trained_model_and_validation_at_the_chosen_latency(syncnet):
    model, loader = checkpoint_validation(syncnet, {"name": "fixed", "tau": 2, "drop": 0.0, "seed": 0})
    assert not model.training and model.compensator.component_name == "syncnet"
    batch = next(iter(loader))
    assert batch.batch_size == 8 or len(loader) == 1  # batches of 8 unless the split is smaller
    assert batch.tau[batch.neighbour_mask].eq(2).all()
    assert getattr(batch, "motion_flow", None) is None  # the world's motion only when asked for
    _, loader = checkpoint_validation(syncnet, {"name": "fixed", "tau": 2, "drop": 0.0, "seed": 0}, {"flow_weight": 1.0})
    assert next(iter(loader)).motion_flow is not None


def test_the_probes_print_their_measurements(syncnet, capsys):
    assert benchmark_script("modulation_probe").main([syncnet, "--tau", "2", "--batches", "1"]) == 0
    assert "change-weighted M" in capsys.readouterr().out
    assert benchmark_script("flow_ceiling").main([syncnet, "--batches", "1"]) == 0
    assert "skill (moving)" in capsys.readouterr().out
