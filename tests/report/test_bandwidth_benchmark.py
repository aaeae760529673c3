"""The bandwidth preset's plan (fine-tunes per message setting, rate sweeps, SyncNet on c = 0 and on the
best setting once it is known), its trade-off table and plot, and the runner that runs steps side by
side in dependency order."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from PIL import Image

from latcoop.bench import benchmark
from latcoop.bench import runner as benchmark_runner
from latcoop.bench.bandwidth import best_setting, setting_label, write_trade_off
from latcoop.bench.presets import PRESETS

PRESET = PRESETS["bandwidth"]
LABELS = [setting_label(m) for m in PRESET.messages]


def _results(folder: Path, method: str, ap: float, rate: float | None, size: int) -> None:
    """A results.json as `latcoop test` writes it, with the fields the report reads."""
    channel = {"name": "fixed", "tau": 0} if rate is None else {
        "name": "bandwidth", "rate_mbit_s": rate, "rate_sigma": 0.0, "processing_ms": 0.0, "jitter_ms": 0.0}
    folder.mkdir(parents=True)
    (folder / "results.json").write_text(json.dumps({
        "method": method, "metrics": {"test/ap@0.3": ap, "test/ap@0.5": ap, "test/ap@0.7": ap},
        "protocol": {"channel": channel, "bytes_per_message": size, "metric": {"iou": [0.5]}, "data": "default"},
    }))


def _sweep(evaluate: Path, label: str, aps: list[float], size: int, method: str = "bev_unet/disconet+none/anchor") -> None:
    kind = "syncnet" if "syncnet" in method else "disconet"
    for job, (rate, ap) in enumerate(zip(PRESET.rates_mbit_s, aps, strict=True)):
        _results(evaluate / f"{kind}-{label}" / str(job), f"{method} [{label}]", ap, rate, size)


def test_settings_are_labelled_by_compression_and_precision():
    assert LABELS == ["c0", "c1", "c2", "c3", "c4", "c0-float16", "c0-int8"]


def test_every_setting_is_fine_tuned_from_the_full_presets_disconet_and_swept_over_every_rate(tmp_path):
    plan = dict(benchmark.steps(PRESET, tmp_path, tmp_path / "eval"))
    base = tmp_path / "train" / "disconet" / "checkpoints" / "last.ckpt"
    assert list(plan)[:2] == ["train-single", "train-disconet"]  # the full preset's, reused
    rates = "channel.rate_mbit_s=" + ",".join(f"{r:g}" for r in PRESET.rates_mbit_s)
    for label, overrides in zip(LABELS, PRESET.messages, strict=True):
        fit = plan[f"train-disconet-{label}"]
        assert f"model.init_from={base}" in fit and set(overrides) <= set(fit)
        test = plan[f"test-disconet-{label}"]
        assert rates in test and "channel=bandwidth" in test and f"tag={label}" in test
        assert f"ckpt_path={tmp_path / 'train' / 'bandwidth' / f'disconet-{label}' / 'checkpoints' / 'last.ckpt'}" in test
    assert "encoder.precision=int8" in plan["train-disconet-c0-int8"]
    # before the DiscoNet sweeps have finished only c = 0 has a SyncNet; it comes after them in the
    # plan (the runner starts ready steps in plan order), so the best setting's SyncNet can train beside it
    names = list(plan)
    assert [n for n in names if n.startswith("train-syncnet")] == ["train-syncnet-c0"]
    assert names.index("train-syncnet-c0") > max(names.index(f"test-disconet-{label}") for label in LABELS)
    assert f"model.init_from={tmp_path / 'train' / 'bandwidth' / 'disconet-c0' / 'checkpoints' / 'last.ckpt'}" in plan["train-syncnet-c0"]


def test_syncnet_joins_the_setting_with_the_best_mean_ap_once_every_sweep_is_done(tmp_path):
    evaluate, rates = tmp_path / "eval", len(PRESET.rates_mbit_s)
    for label in LABELS[:-1]:
        # c3 is best on average though c0 wins at the highest rate
        aps = [0.6] * rates if label == "c3" else [0.5] * (rates - 1) + [0.8 if label == "c0" else 0.5]
        _sweep(evaluate, label, aps, 1000)
    assert best_setting(evaluate, LABELS, rates) is None  # c0-int8 not tested yet
    names = [n for n, _ in benchmark.steps(PRESET, tmp_path, evaluate)]
    assert "train-syncnet-c3" not in names
    _sweep(evaluate, "c0-int8", [0.4] * rates, 1000)
    assert best_setting(evaluate, LABELS, rates) == "c3"
    plan = dict(benchmark.steps(PRESET, tmp_path, evaluate))
    assert [n for n in plan if n.startswith("train-syncnet")] == ["train-syncnet-c0", "train-syncnet-c3"]
    fit = plan["train-syncnet-c3"]
    assert "encoder.compression=3" in fit and "model=two_stage" in fit  # SyncNet on the c3 detector, its bottleneck built
    assert "tag=c3" in plan["test-syncnet-c3"]


def test_trade_off_table_and_plot_mark_the_best_setting_per_rate(tmp_path):
    evaluate, rates = tmp_path / "eval", len(PRESET.rates_mbit_s)
    # c0 (large) loses at low rates, c4 (small) at high rates; SyncNet on c0 is best at the top rate
    _sweep(evaluate, "c0", [0.30] * 4 + [0.70] * (rates - 4), 262144)
    _sweep(evaluate, "c4", [0.60] * rates, 16384)
    _sweep(evaluate, "c0", [0.30] * (rates - 1) + [0.75], 262144, method="bev_unet/disconet+syncnet/anchor")
    _results(evaluate / "single" / "0", "bev_unet/single+none/anchor", 0.35, None, 0)
    plot, table = write_trade_off(evaluate, tmp_path)
    lines = table.splitlines()
    assert lines[0] == "| link rate (Mbit/s) | DiscoNet c0 | DiscoNet c4 | DiscoNet + SyncNet c0 | best |"
    assert lines[2].startswith("| bytes / message | 262144 | 16384 | 262144 |")
    body = {float(line.split("|")[1]): line for line in lines[3:3 + rates]}
    assert body[0.5].endswith("| DiscoNet c4 |") and "**60.0**" in body[0.5]
    assert body[10.0].rstrip().endswith("| DiscoNet c0 |") and "**70.0**" in body[10.0]
    assert body[PRESET.rates_mbit_s[-1]].endswith("| DiscoNet + SyncNet c0 |") and "**75.0**" in body[PRESET.rates_mbit_s[-1]]
    # the mean latency in brackets: 8 * bytes / rate, no processing or jitter in these runs
    assert f"({8 * 262144 / 1e6 / 0.2:.1f})" in body[1.0]
    assert "single agent (sends nothing): 35.0" in table
    assert (tmp_path / "trade_off.md").read_text().endswith(table)
    with Image.open(plot) as image:
        assert image.format == "PNG" and image.size[0] > 600


def _fake_step(monkeypatch, log: list) -> None:
    """Steps that sleep, record start and end, and write results.json into their hydra.run.dir (or fail)."""

    def start(name, args, logs, threads):
        logs.mkdir(parents=True, exist_ok=True)
        folder = benchmark_runner.arg_value(args, "hydra.run.dir")
        code = "import sys; sys.exit(3)" if "fail" in name else (
            f"import time, pathlib; time.sleep(0.6); p = pathlib.Path({folder!r}); p.mkdir(parents=True); "
            "(p / 'results.json').write_text('{\"wall_s\": 0.6}')"
        )
        log.append(("start", name, time.perf_counter(), threads))
        (logs / f"{name}.log").write_text("it went wrong\n" if "fail" in name else "")
        return subprocess.Popen([sys.executable, "-c", code]), time.perf_counter()

    monkeypatch.setattr(benchmark_runner, "start_step", start)
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)


def test_runner_runs_independent_steps_side_by_side_and_a_dependent_one_after(tmp_path, monkeypatch):
    log: list = []
    _fake_step(monkeypatch, log)
    ckpt = lambda name: tmp_path / name / "checkpoints" / "last.ckpt"  # noqa: E731
    plan = [
        ("train-a", ["fit", f"hydra.run.dir={tmp_path / 'a'}"]),
        ("train-b", ["fit", f"hydra.run.dir={tmp_path / 'b'}"]),
        ("train-c", ["fit", f"model.init_from={ckpt('a')}", f"hydra.run.dir={tmp_path / 'c'}"]),
    ]
    grown = [("train-d", ["fit", f"model.init_from={ckpt('c')}", f"hydra.run.dir={tmp_path / 'd'}"])]
    # the plan grows once c has finished, as the bandwidth preset's does once its sweeps are done
    walls, reused = benchmark_runner.run_plan(lambda: plan + (grown if (tmp_path / "c" / "results.json").exists() else []),
                                       tmp_path / "logs", jobs=2)
    assert set(walls) == {"train-a", "train-b", "train-c", "train-d"} and not reused
    starts = [entry[1] for entry in log]
    assert starts[:2] == ["train-a", "train-b"] and starts[2:] == ["train-c", "train-d"]
    assert {entry[3] for entry in log} == {max(1, (os.cpu_count() or 1) // 2)}
    # a second invocation reuses everything
    log.clear()
    walls, reused = benchmark_runner.run_plan(lambda: plan + grown, tmp_path / "logs", jobs=2)
    assert not log and reused == set(walls) and walls["train-a"] == 0.6


def test_runner_stops_at_a_failed_step_naming_its_log(tmp_path, monkeypatch):
    _fake_step(monkeypatch, [])
    plan = [("train-fail", ["fit", f"hydra.run.dir={tmp_path / 'x'}"])]
    with pytest.raises(SystemExit, match=r"train-fail failed \(exit 3\).*train-fail.log:\nit went wrong"):
        benchmark_runner.run_plan(lambda: plan, tmp_path / "logs", jobs=1)


def test_runner_refuses_steps_whose_checkpoints_no_step_makes(tmp_path, monkeypatch):
    _fake_step(monkeypatch, [])
    plan = [("test-x", ["test", f"ckpt_path={tmp_path / 'nowhere' / 'checkpoints' / 'last.ckpt'}"])]
    with pytest.raises(SystemExit, match="test-x read checkpoints that no step makes"):
        benchmark_runner.run_plan(lambda: plan, tmp_path / "logs", jobs=1)
