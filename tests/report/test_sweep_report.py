"""A tiny-world latency sweep turned into a report: one row per run, a real PNG, refusals."""

from __future__ import annotations

import json
import shutil

import pytest
from helpers import TINY_FIT
from PIL import Image

from latcoop.cli.main import main
from latcoop.reporting.report import collect


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    root = tmp_path_factory.mktemp("sweep")
    assert main(["fit", *TINY_FIT, f"hydra.run.dir={root}/fit"]) == 0
    ckpt = root / "fit" / "checkpoints" / "last.ckpt"
    assert main(["test", "-m", f"ckpt_path={ckpt}", "channel=fixed", "channel.tau=0,2,4", "logger=none",
                 "trainer.limit_test_batches=2", f"hydra.sweep.dir={root}/sweep"]) == 0
    return root / "sweep"


def test_report_has_one_row_per_run_and_a_png(sweep, capsys):
    assert main(["report", str(sweep)]) == 0
    main_table, distance = (sweep / "report.md").read_text().split("AP@0.5 by distance")
    table = main_table.strip().splitlines()
    assert len(table) == 2 + 3  # header, separator, one row per latency
    assert [float(line.split("|")[3]) for line in table[2:]] == [0, 2, 4]
    distance_rows = [line for line in distance.splitlines() if line.startswith("| ") and "method" not in line]
    assert len(distance_rows) == 3 and "0-10m" in distance and "32m+" in distance
    csv_rows = (sweep / "report.csv").read_text().strip().splitlines()
    assert len(csv_rows) == 1 + 3
    with Image.open(sweep / "ap_vs_latency.png") as image:
        assert image.format == "PNG" and image.size[0] > 300
    for row in collect(sweep):
        results = json.loads((sweep / row["run"] / "results.json").read_text())
        assert results["protocol"]["channel"]["name"] == "fixed"
        assert results["protocol"]["metric"]["iou_thresholds"]


def test_report_refuses_a_folder_without_runs(tmp_path, capsys):
    assert main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "No runs under" in err and str(tmp_path) in err


@pytest.mark.parametrize("content", ["{}", "[1, 2]", '{"metrics": {}}', '"text"'])
def test_report_refuses_a_results_file_that_is_not_one(sweep, tmp_path, capsys, content):
    broken = tmp_path / "broken"
    shutil.copytree(sweep, broken)
    (broken / "report.md").unlink(missing_ok=True)  # from an earlier test's report of the sweep
    bad = sorted(broken.rglob("results.json"))[0]
    bad.write_text(content)
    assert main(["report", str(broken)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "not a latcoop results file" in err and "Traceback" not in err
    assert not (broken / "report.md").exists()


def test_report_help(capsys):
    assert main(["report", "--help"]) == 0
    assert "Usage: latcoop report" in capsys.readouterr().out


def test_report_refuses_mismatched_protocols(sweep, tmp_path, capsys):
    mixed = tmp_path / "mixed"
    shutil.copytree(sweep, mixed)
    other = sorted(mixed.rglob("results.json"))[-1]
    results = json.loads(other.read_text())
    results["protocol"]["gt_rule"] = "all"
    other.write_text(json.dumps(results))
    assert main(["report", str(mixed)]) == 2
    err = capsys.readouterr().err
    assert "different protocols" in err and "gt_rule" in err
    assert main(["report", str(mixed), "mixed=true"]) == 0  # told to: one table, each row naming its world
    assert "world" in (mixed / "report.csv").read_text().splitlines()[0]


def test_a_single_latency_report_draws_bars(sweep, tmp_path):
    one = tmp_path / "one"
    first = sorted(sweep.rglob("results.json"))[0]
    for name, ap in (("a", 0.25), ("b", 0.5)):  # two methods at the same latency
        results = json.loads(first.read_text())
        results["method"], results["metrics"]["test/ap@0.5"] = name, ap
        (one / name).mkdir(parents=True)
        (one / name / "results.json").write_text(json.dumps(results))
    assert main(["report", str(one)]) == 0
    assert not (one / "ap_vs_latency.png").exists()
    with Image.open(one / "ap_by_method.png") as image:
        assert image.format == "PNG" and image.size[0] > 300
    assert [r["method"] for r in collect(one)] == ["a", "b"]


def test_runs_on_different_worlds_do_not_share_a_report(sweep, tmp_path, capsys):
    import yaml

    from latcoop.core.fingerprint import world_fingerprint

    runs = sorted(sweep.rglob("results.json"))
    worlds = {json.loads(p.read_text())["protocol"]["world"] for p in runs}
    assert len(worlds) == 1 and next(iter(worlds)).startswith("synthetic-")
    # the fingerprint follows the world, not how it is loaded
    base = {"name": "synthetic", "frames": 20, "town": {"blocks": 2}, "batch_size": 4}
    assert world_fingerprint(base) == world_fingerprint({**base, "batch_size": 16, "num_workers": 2})
    assert world_fingerprint(base) == world_fingerprint({**base, "shuffle_seed": 43})  # the order, not the world
    assert world_fingerprint(base) != world_fingerprint({**base, "town": {"blocks": 3}})
    mixed = tmp_path / "mixed"
    shutil.copytree(sweep, mixed)
    other = sorted(mixed.rglob("results.json"))[-1]
    results = json.loads(other.read_text())
    results["protocol"]["world"] = world_fingerprint({**base, "town": {"blocks": 3}})
    other.write_text(json.dumps(results))
    assert main(["report", str(mixed)]) == 0  # the run's config.yaml still names the same world: it wins
    config = other.parent / "config.yaml"
    cfg = yaml.safe_load(config.read_text())
    cfg["data"]["town"]["blocks"] += 1
    config.write_text(yaml.safe_dump(cfg))
    capsys.readouterr()
    assert main(["report", str(mixed)]) == 2
    assert "'world'" in capsys.readouterr().err


def test_a_pose_error_sweep_reports_the_std_and_draws_ap_against_it(sweep, tmp_path):
    from latcoop.reporting.report import write_report

    for i, std in enumerate((0.0, 0.2, 0.4)):
        for run in sorted(sweep.rglob("results.json"))[:2]:  # tau = 0 and 2
            results = json.loads(run.read_text())
            results["protocol"]["pose_error"] = {"name": "none"} if std == 0 else {"name": "gaussian", "std_x_m": std}
            target = tmp_path / f"pose{i}" / run.parent.name / "results.json"
            target.parent.mkdir(parents=True)
            target.write_text(json.dumps(results))
    paths = write_report(tmp_path)
    assert paths["plot"].name == "ap_vs_pose_error.png" and Image.open(paths["plot"]).format == "PNG"
    header, _, *lines = (tmp_path / "report.md").read_text().split("AP@0.5 by distance")[0].strip().splitlines()
    assert "pose error std (m)" in header and len(lines) == 6
    assert sorted(line.split(" | ")[3] for line in lines) == ["0", "0", "0.2", "0.2", "0.4", "0.4"]
