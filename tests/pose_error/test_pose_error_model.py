"""The pose-error models on their own: distributions against closed forms, seeding, bad input."""

from __future__ import annotations

import io
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from latcoop.core import registry
from latcoop.core.errors import ConfigError
from latcoop.geometry import se2
from latcoop.latency.channel import FixedChannel
from latcoop.latency.frames import FRAME_S
from latcoop.latency.pose_error import DriftPoseError, GaussianPoseError, NoPoseError
from latcoop.latency.pose_error.base import perturb

CONF = Path(__file__).resolve().parents[2] / "conf"
STD = np.array([0.3, 0.1, math.radians(0.5)])  # x m, y m, yaw rad (0.5 degrees)


def _lag_correlation(e: np.ndarray, lag: int) -> np.ndarray:
    """Pooled correlation [3] of errors [A, T, 3] ``lag`` frames apart (known mean 0)."""
    a, b = e[:, : e.shape[1] - lag], e[:, lag:]
    return (a * b).mean(axis=(0, 1)) / np.sqrt((a * a).mean(axis=(0, 1)) * (b * b).mean(axis=(0, 1)))


def test_gaussian_matches_its_distribution():
    model = GaussianPoseError(std_x_m=0.3, std_y_m=0.1, std_yaw_deg=0.5)
    e = model.errors("train", 0, num_agents=200, num_frames=1000)  # 200,000 draws per axis
    n = e.shape[0] * e.shape[1]
    assert e.shape == (200, 1000, 3) and e.dtype == np.float64
    # 5 standard errors: mean sigma / sqrt(n), std sigma / sqrt(2n), correlations 1 / sqrt(n)
    assert np.all(np.abs(e.mean(axis=(0, 1))) < 5 * STD / math.sqrt(n))
    assert np.all(np.abs(e.std(axis=(0, 1)) / STD - 1) < 5 / math.sqrt(2 * n))
    assert np.all(np.abs(_lag_correlation(e, 1)) < 5 / math.sqrt(n))  # independent per frame
    flat = e.reshape(-1, 3)
    assert np.all(np.abs(np.corrcoef(flat.T)[np.triu_indices(3, 1)]) < 5 / math.sqrt(n))  # and per axis


@pytest.mark.parametrize("time_constant", [0.5, 2.0, 10.0])
def test_drift_matches_the_ornstein_uhlenbeck_closed_form(time_constant):
    model = DriftPoseError(time_constant_s=time_constant, std_x_m=0.3, std_y_m=0.1, std_yaw_deg=0.5)
    rho = math.exp(-FRAME_S / time_constant)
    assert model.rho == pytest.approx(rho, rel=1e-15) and FRAME_S == 0.2
    a, t = 4000, 100
    e = model.errors("val", 3, num_agents=a, num_frames=t)
    # stationary from the first frame: mean 0 and the configured std at every frame (across agents)
    for frame in (0, t // 2, t - 1):
        assert np.all(np.abs(e[:, frame].mean(0)) < 5 * STD / math.sqrt(a))
        assert np.all(np.abs(e[:, frame].std(0) / STD - 1) < 5 / math.sqrt(2 * a))
    # pooled over correlated frames the estimators' variance grows by (1 + rho^2) / (1 - rho^2)
    inflation = (1 + rho**2) / (1 - rho**2)
    n = a * t
    assert np.all(np.abs(e.std(axis=(0, 1)) / STD - 1) < 5 * math.sqrt(inflation / (2 * n)))
    # autocorrelation rho^m (lag-1: exp(-dt / T)); the estimator's standard error is about sqrt((1 - rho^2m) / n)
    for lag in (1, 2, 5):
        expected = rho**lag
        tolerance = 5 * math.sqrt((1 + rho**2) * (1 - expected**2) / (1 - rho**2) / n) + 1e-3
        assert np.all(np.abs(_lag_correlation(e, lag) - expected) < tolerance), (lag, _lag_correlation(e, lag), expected)


def test_drift_equals_a_direct_simulation_of_the_recursion():
    """The vectorised product equals e[n] = rho e[n-1] + sqrt(1 - rho^2) std w[n] on the same draws."""
    model = DriftPoseError(time_constant_s=1.5, std_x_m=0.4, std_y_m=0.2, std_yaw_deg=1.0, seed=9)
    e = model.errors("test", 2, num_agents=5, num_frames=60, epoch=1)
    w = model.generator("test", 2, epoch=1).standard_normal((5, 60, 3))
    rho = math.exp(-0.2 / 1.5)
    std = np.array([0.4, 0.2, math.radians(1.0)])
    direct = np.zeros_like(w)
    direct[:, 0] = std * w[:, 0]
    for n in range(1, 60):  # the reference recursion, frame by frame
        direct[:, n] = rho * direct[:, n - 1] + math.sqrt(1 - rho**2) * std * w[:, n]
    np.testing.assert_allclose(e, direct, rtol=1e-12, atol=1e-14)


def test_a_large_time_constant_is_a_constant_offset_and_a_tiny_one_is_white():
    slow = DriftPoseError(time_constant_s=1e9).errors("train", 0, 3, 40)
    assert np.allclose(slow, slow[:, :1], atol=1e-4)
    white = DriftPoseError(time_constant_s=1e-6, seed=4).errors("train", 0, 3, 40)
    assert np.array_equal(white, GaussianPoseError(seed=4).errors("train", 0, 3, 40))  # rho = 0


def test_draws_are_a_function_of_seed_split_scene_and_epoch():
    model = GaussianPoseError(seed=5)
    base = model.errors("train", 1, 3, 20, epoch=0)
    assert np.array_equal(base, GaussianPoseError(seed=5).errors("train", 1, 3, 20, epoch=0))  # rebuilt: same
    for other in (
        GaussianPoseError(seed=6).errors("train", 1, 3, 20, epoch=0),
        model.errors("val", 1, 3, 20, epoch=0),
        model.errors("train", 2, 3, 20, epoch=0),
        model.errors("train", 1, 3, 20, epoch=1),
    ):
        assert not np.allclose(base, other)
    # not the channel's stream, even with equal seeds and scene = sample index
    channel = FixedChannel(seed=5).generator("train", 1, 0).standard_normal((3, 20, 3))
    assert not np.allclose(base / model.std, channel)


def test_same_errors_in_another_process():
    """A data-loader worker or a DDP rank is another process: it draws the same errors."""
    code = (
        "from latcoop.latency.pose_error import DriftPoseError;"
        "import sys, numpy as np;"
        "np.save(sys.stdout.buffer, DriftPoseError(time_constant_s=2.0, seed=3).errors('test', 4, 5, 30, epoch=2))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, check=True, timeout=120)
    theirs = np.load(io.BytesIO(out.stdout))
    assert np.array_equal(theirs, DriftPoseError(time_constant_s=2.0, seed=3).errors("test", 4, 5, 30, epoch=2))


def test_the_error_is_applied_in_the_agents_own_frame():
    gen = np.random.default_rng(0)
    poses = np.concatenate([gen.uniform(-50, 50, (4, 7, 2)), gen.uniform(-math.pi, math.pi, (4, 7, 1))], -1)
    errors = gen.normal(0, 0.5, (4, 7, 3))
    expected = se2.compose(torch.from_numpy(poses), torch.from_numpy(errors)).numpy()
    got = perturb(poses, errors)
    np.testing.assert_allclose(got[..., :2], expected[..., :2], atol=1e-12)
    np.testing.assert_allclose(se2.wrap_angle(torch.from_numpy(got[..., 2] - expected[..., 2])).numpy(), 0, atol=1e-12)
    # a zero error leaves the poses bit for bit; none draws nothing
    assert np.array_equal(perturb(poses, np.zeros_like(poses)), poses)
    assert np.array_equal(perturb(poses, GaussianPoseError(0.0, 0.0, 0.0).errors("train", 0, 4, 7)), poses)
    assert NoPoseError().reported(poses, "train", 0) is poses


def test_the_presets_hold_the_published_errors_and_the_root_default_is_exact_poses():
    # (every YAML's keys against its constructor: foundation/test_component_contract.py)
    built = {}
    for path in sorted((CONF / "pose_error").glob("*.yaml")):
        built[path.stem] = registry.build("pose_error", OmegaConf.to_container(OmegaConf.load(path)))
    assert built["gaussian"].std_x_m == 0.2 and built["gaussian"].std_yaw_deg == 0.2 and built["gaussian"].ego is False
    assert built["drift"].time_constant_s == 5.0
    defaults = OmegaConf.to_container(OmegaConf.load(CONF / "config.yaml").defaults)
    assert {"pose_error": "none"} in defaults  # the root default: exact poses


BAD = [
    ("gaussian", {"std_x_m": -0.1}, r"^pose_error\.std_x_m=-0\.1 is not a standard deviation in metres: .*pose_error\.std_x_m=0\.2"),
    ("gaussian", {"std_y_m": float("nan")}, r"pose_error\.std_y_m=nan is not a number a run can use"),  # any argument's nan
    ("drift", {"std_yaw_deg": -1}, r"^pose_error\.std_yaw_deg=-1 is not a standard deviation in degrees"),
    ("drift", {"time_constant_s": 0}, r"^pose_error\.time_constant_s=0 is not a time constant in seconds: give a finite number > 0"),
    ("drift", {"time_constant_s": -2.0}, r"^pose_error\.time_constant_s=-2\.0 is not a time constant in seconds.*pose_error=gaussian"),
    ("gaussian", {"std_x_cm": 20}, r"does not take 'std_x_cm'.*std_x_m, std_y_m, std_yaw_deg, ego, seed"),
    ("gaussian", {"ego": "yes"}, r"pose_error\.ego='yes' \(str\) does not fit the expected type bool"),
]


@pytest.mark.parametrize(("name", "args", "message"), BAD, ids=[f"{n}-{next(iter(a))}" for n, a, _ in BAD])
def test_bad_input_is_one_clear_line(name, args, message):
    with pytest.raises(ConfigError, match=message) as err:
        registry.build("pose_error", {"name": name, **args})
    assert "\n" not in str(err.value)


def test_bad_input_when_built_directly():
    with pytest.raises(ConfigError, match=r"pose_error\.std_x_m=-0\.5"):
        GaussianPoseError(std_x_m=-0.5)
    with pytest.raises(ConfigError, match=r"pose_error\.time_constant_s=inf"):
        DriftPoseError(time_constant_s=float("inf"))
    with pytest.raises(ConfigError, match=r"pose_error\.ego=1 must be true or false"):
        GaussianPoseError(ego=1)
