"""A multirun frees each finished job's model: a sweep's memory does not grow with its length."""

from __future__ import annotations

import gc

from helpers import TINY_FIT

from latcoop.cli.main import main
from latcoop.model.detector import CollaborativeDetector


def _live_detectors() -> int:
    return sum(type(o) is CollaborativeDetector for o in gc.get_objects())  # type(): isinstance would touch deprecated proxies


def test_no_model_of_a_finished_job_stays_alive(tmp_path):
    assert main(["fit", *TINY_FIT, f"hydra.run.dir={tmp_path}/fit"]) == 0
    ckpt = tmp_path / "fit" / "checkpoints" / "last.ckpt"
    gc.collect()
    before = _live_detectors()
    # With the automatic collector off, only the CLI's own collection after each job can free the
    # reference cycles between a job's model and its trainer.
    gc.disable()
    try:
        assert main(["test", "-m", f"ckpt_path={ckpt}", "channel=fixed", "channel.tau=0,2,4", "logger=none",
                     "trainer.limit_test_batches=1", f"hydra.sweep.dir={tmp_path}/sweep"]) == 0
        assert _live_detectors() == before
    finally:
        gc.enable()
