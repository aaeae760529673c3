"""Stage-2 learning curves read from the CSV logger's metrics.csv."""

from __future__ import annotations

import math

import pytest

from latcoop.reporting.learning_curve import learning_curves, main, read_curve

HEADER = ("epoch,step,train/loss,val/ap@0.5,val/confidence,val/skill_all,val/skill_moving,val/skill_static,"
          "val/confidence_moving,val/confidence_static\n")


def test_curve_keeps_validation_rows_in_order(tmp_path):
    run = tmp_path / "syncnet"
    run.mkdir()
    (run / "metrics.csv").write_text(
        HEADER
        + "0,9,1.5,,,,,,,\n"  # a training row: not a validation
        + "0,49,,0.58,0.49,0.05,0.21,-0.01,0.61,0.45\n"
        + "1,99,,0.60,0.47,0.07,0.30,,,\n"  # a missing value stays missing
    )
    points = read_curve(run)
    assert [p["step"] for p in points] == [49, 99]
    assert points[0]["val/skill_moving"] == 0.21 and points[1]["val/ap@0.5"] == 0.60
    assert math.isnan(points[1]["val/skill_static"])
    result = learning_curves({"syncnet": run, "ve": tmp_path / "never-trained"}, tmp_path)
    assert result["plot"].is_file() and result["plot"].stat().st_size > 0
    rows = [line for line in result["markdown"].splitlines() if line.startswith("| syncnet")]
    assert rows == [
        "| syncnet | 49 | 0.210 | -0.010 | 0.050 | 0.490 | 0.610 | 0.450 | 58.0 |",
        "| syncnet | 99 | 0.300 |  | 0.070 | 0.470 |  |  | 60.0 |",
    ]


def test_no_curves_without_runs(tmp_path):
    assert learning_curves({"syncnet": tmp_path / "missing"}, tmp_path) == {"markdown": "", "plot": None}


def test_the_command_writes_the_table_and_plot(tmp_path, capsys):
    run = tmp_path / "syncnet"
    run.mkdir()
    (run / "metrics.csv").write_text(HEADER + "0,49,,0.58,0.49,0.05,0.21,-0.01,0.61,0.45\n")
    assert main(["--out", str(tmp_path / "out"), f"with gate={run}"]) == 0
    table = (tmp_path / "out" / "curves.md").read_text().splitlines()
    assert table[-1] == "| with gate | 49 | 0.210 | -0.010 | 0.050 | 0.490 | 0.610 | 0.450 | 58.0 |"
    assert (tmp_path / "out" / "stage2_curve.png").stat().st_size > 0


@pytest.mark.parametrize("item, says", [("syncnet", "NAME=RUN_FOLDER"), ("a=missing-folder", "metrics.csv does not exist")])
def test_the_command_rejects_bad_runs_in_one_line(item, says, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["--out", str(tmp_path), item])
    assert exit_.value.code == 2 and says in capsys.readouterr().err
