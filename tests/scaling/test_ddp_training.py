"""Training with 2 CPU DDP processes on the tiny world gives the test AP of a single process."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from latcoop.cli.main import main

sys.path.insert(0, str(Path(__file__).parent))
from scaling_helpers import TINY, results  # noqa: E402

# DDP without SyncBatchNorm (CPU) normalises over each rank's half batch, and the detection loss is
# normalised by each rank's positives: the two trainings follow the same data but not bit for bit.
TRAINING_TOLERANCE = 0.05  # absolute, on AP in [0, 1]; and relative on the test loss


@pytest.mark.slow
def test_ddp_fit_matches_single_process_and_its_test_ap_is_exact(isolated_runs, capfd):
    # 2 ranks x 2 samples per step see the samples 1 process sees with 4 per step (interleaved shards).
    assert main(["fit", *TINY, "trainer=ddp_cpu", "data.batch_size=2"]) == 0
    # the spawned rank 0 prints the progress lines (it does not inherit Hydra's logging), once
    assert capfd.readouterr().err.count("epoch 1 validation") == 1
    (ddp,) = results(isolated_runs)
    # the spawned ranks' speed reaches results.json (the main process trained nothing itself)
    assert ddp["speed"]["train_samples_per_s"] > 0 and ddp["speed"]["test_ms_per_ego_frame"] > 0
    assert main(["fit", *TINY, "trainer=cpu", "data.batch_size=4"]) == 0
    single = results(isolated_runs)[-1]
    for key in ("test/ap@0.3", "test/ap@0.5", "test/ap@0.7"):
        assert ddp["metrics"][key] == pytest.approx(single["metrics"][key], abs=TRAINING_TOLERANCE)
    assert ddp["metrics"]["test/loss"] == pytest.approx(single["metrics"]["test/loss"], rel=TRAINING_TOLERANCE)

    # The DDP run's own test (13 samples per rank, gathered) against one process on its checkpoint.
    best = sorted((ddp["folder"] / "checkpoints").glob("best-*.ckpt"))[-1]
    assert main(["test", f"ckpt_path={best}", "logger=csv", "trainer=cpu", "data.batch_size=2"]) == 0
    again = results(isolated_runs)[-1]
    for key in ("test/ap@0.3", "test/ap@0.5", "test/ap@0.7"):
        assert ddp["metrics"][key] == again["metrics"][key]
    # The loss is not a per-sample mean (normalised by each batch's positives): batches differ, so ~.
    assert ddp["metrics"]["test/loss"] == pytest.approx(again["metrics"]["test/loss"], rel=0.02)
