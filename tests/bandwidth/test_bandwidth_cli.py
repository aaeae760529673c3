"""Bytes per message through the command line: logged at test, stored in results.json, a report
column; the bandwidth channel's latency follows the compression (bad input: tests/foundation/test_cli_bad_input.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from omegaconf import OmegaConf

from latcoop.cli.main import main
from latcoop.reporting.report import collect
from latcoop.run.build import build_datamodule


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """An untrained DiscoNet tested under the bandwidth channel with messages of c = 0 and c = 2."""
    root = tmp_path_factory.mktemp("bandwidth")
    assert main(["test", "-m", "untrained=true", "data=tiny", "channel=bandwidth", "channel.rate_mbit_s=2.0",
                 "encoder.compression=0,2", "logger=none", "trainer.limit_test_batches=3",
                 f"hydra.sweep.dir={root}/sweep"]) == 0
    return root / "sweep"


def test_bytes_are_logged_and_stored(sweep):
    runs = {}
    for path in sorted(sweep.rglob("results.json")):
        results = json.loads(path.read_text())
        runs[results["protocol"]["bytes_per_message"]] = results
    assert sorted(runs) == [16 * 16 * 16 * 4, 64 * 16 * 16 * 4]  # tiny world: 16 x 16 features, C = 64 / 2**c
    for size, results in runs.items():
        metrics = results["metrics"]
        assert metrics["test/bytes_per_message"] == size
        # per ego frame: the delivered messages of its J = 2 links, on average
        assert 0 < metrics["test/bytes_per_ego_frame"] <= 2 * size
    share = {size: r["metrics"]["test/bytes_per_ego_frame"] / size for size, r in runs.items()}
    assert share[16 * 16 * 16 * 4] >= share[64 * 16 * 16 * 4]  # smaller messages are dropped no more often


def test_bytes_per_ego_frame_counts_the_delivered_messages(sweep):
    path = next(p for p in sweep.rglob("results.json") if json.loads(p.read_text())["protocol"]["bytes_per_message"] == 65536)
    cfg = OmegaConf.load(path.parent / "config.yaml")  # the run's resolved config
    datamodule = build_datamodule(cfg)
    datamodule.setup("test")
    delivered = [batch.neighbour_mask.sum(1) for _, batch in zip(range(3), datamodule.test_dataloader(), strict=False)]
    expected = float(np.concatenate([d.numpy() for d in delivered]).mean()) * 65536
    assert json.loads(path.read_text())["metrics"]["test/bytes_per_ego_frame"] == pytest.approx(expected)


def test_report_shows_bytes_and_the_bandwidth_latency(sweep, capsys):
    assert main(["report", str(sweep)]) == 0
    table = (sweep / "report.md").read_text().split("AP@0.5 by distance")[0].strip().splitlines()
    assert "| bytes/message |" in table[0]
    cells = [[c.strip() for c in line.split("|")] for line in table[2:]]
    by_size = {int(row[4]): float(row[3]) for row in cells}  # bytes/message -> latency (frames)
    assert sorted(by_size) == [16384, 65536]
    # mean latency: 20 ms + 8 B / 2 Mbit/s * exp(0.5**2 / 2) + 10 ms, in frames of 0.2 s
    for size, latency in by_size.items():
        assert latency == pytest.approx((0.03 + 8 * size / 2e6 * np.exp(0.125)) / 0.2, rel=1e-4)
    rows = collect(sweep)
    assert sorted(r["bytes_per_message"] for r in rows) == [16384, 65536]
    assert "bytes_per_message" in (sweep / "report.csv").read_text().splitlines()[0]
