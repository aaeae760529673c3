"""Bad pose-error input on the command line: exit 2 with one `latcoop: error:` line naming the key."""

from __future__ import annotations

import pytest

from latcoop.cli import main

QUICK = ["fit", "data=random", "data.grid.cell=2.0", "logger=none", "trainer=debug"]

CASES = {
    "negative std": (["pose_error=gaussian", "pose_error.std_x_m=-0.5"], "pose_error.std_x_m=-0.5 is not a standard deviation in metres"),
    "negative yaw std": (["pose_error=drift", "pose_error.std_yaw_deg=-1"], "pose_error.std_yaw_deg=-1 is not a standard deviation in degrees"),
    "zero time constant": (["pose_error=drift", "pose_error.time_constant_s=0"], "pose_error.time_constant_s=0 is not a time constant in seconds"),
    "unknown unit": (["pose_error=gaussian", "pose_error.std_x_cm=20"], "did you mean pose_error.std_x_m="),
    "unknown option": (["pose_error=gauss"], "Did you mean 'gaussian'?"),
    "data without poses": (["pose_error=gaussian"], "data=random does not model pose error"),
}


@pytest.mark.parametrize("case", CASES)
def test_bad_pose_error_is_one_line(case, capsys, isolated_runs):
    overrides, expected = CASES[case]
    assert main([*QUICK, *overrides]) == 2
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.startswith("latcoop: error:")]
    assert len(lines) == 1 and expected in lines[0], err
    assert "Traceback" not in err
    assert not list(isolated_runs.rglob("results.json"))
