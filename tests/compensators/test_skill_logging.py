"""The skill metric as a run logs it: a tiny fit of a time-modulated compensator writes skill and
time modulation's confidence M per region and latency into results.json."""

from __future__ import annotations

import json

from helpers import TINY_FIT

from latcoop.cli.main import main


def test_a_fit_logs_skill_and_confidence_per_region(tmp_path):
    # syncnet_direct starts equal to `none`; a fixed latency makes every link late by 3 frames
    args = ["fit", *TINY_FIT, "method=disconet_syncnet_direct", "channel=fixed", "channel.tau=3",
            f"hydra.run.dir={tmp_path}/fit"]
    assert main(args) == 0
    metrics = json.loads((tmp_path / "fit" / "results.json").read_text())["metrics"]
    for key in ("skill_all", "skill_moving", "skill_static", "skill_moving@tau3"):
        assert f"val/{key}" in metrics
    confidence = {region: metrics[f"val/confidence{region}@tau3"] for region in ("", "_moving", "_static")}
    assert all(0.0 < value < 1.0 for value in confidence.values())
    # the mean over all cells is a cell-weighted mean of the two regions, so it lies between them
    low, high = sorted((confidence["_moving"], confidence["_static"]))
    assert low - 1e-6 <= confidence[""] <= high + 1e-6
    assert metrics["val/confidence"] == confidence[""]  # one latency seen: overall = per tau
