"""The batched Kalman late-fusion compensator against filterpy's KalmanFilter."""

import numpy as np
import pytest
import torch
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter
from torch import Tensor

from latcoop.components.compensators.kalman import KalmanCompensator, greedy_match
from latcoop.core import registry
from latcoop.core.errors import ConfigError, DataError
from latcoop.model.pairing import check_pairing

DT, Q, R, V0 = 0.2, 2.0, 0.09, 50.0


def filterpy_track(measurements, tau):
    """measurements: list over frames of (x, y) or None; -> centre predicted tau frames after the last frame."""
    kf = KalmanFilter(dim_x=4, dim_z=2)
    kf.F = np.array([[1, 0, DT, 0], [0, 1, 0, DT], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=float)
    kf.H = np.array([[1, 0, 0, 0], [0, 1, 0, 0]], dtype=float)
    kf.Q = Q_discrete_white_noise(dim=2, dt=DT, var=Q, block_size=2, order_by_dim=False)
    kf.R = np.eye(2) * R
    started = False
    for z in measurements:
        if not started:
            if z is None:
                continue
            kf.x = np.array([z[0], z[1], 0.0, 0.0])
            kf.P = np.diag([R, R, V0, V0])
            started = True
            continue
        kf.predict()
        if z is not None:
            kf.update(np.asarray(z, dtype=float))
    for _ in range(tau):
        kf.predict()
    return kf.x[:2]


def random_scene(seed, E=3, k=4, D=4):
    """Well-separated objects moving at constant velocity with noisy centres, shuffled per frame."""
    rng = np.random.default_rng(seed)
    boxes = np.zeros((E, k, D, 5))
    scores = rng.uniform(0.3, 1.0, size=(E, k, D))
    mask = np.zeros((E, k, D), dtype=bool)
    truth = {}  # (link, object) -> list of measurements per frame
    for e in range(E):
        n_objects = D - 1  # one free slot per frame: objects may appear late or vanish
        start = rng.uniform(-20, 20, size=2)
        order = rng.permutation(D)  # detection slot of each object, rotated every frame
        for o in range(n_objects):
            centre = start + np.array([15.0 * o, 0.0]) + rng.uniform(-1, 1, size=2)
            velocity = rng.uniform(-8, 8, size=2)
            length = 3.0 + 0.1 * o + e  # identifies the object in the output
            first = 0 if o != 1 else 1  # object 1 appears one frame late
            measured = []
            for q in range(k):
                skip = q < first or (o == 2 and q == 1)  # object 2 is missed once (coasts)
                if skip:
                    measured.append(None)
                    continue
                z = centre + velocity * DT * q + rng.normal(0, 0.1, size=2)
                measured.append(z)
                slot = (order[o] + q) % D
                boxes[e, q, slot] = [z[0], z[1], length, 1.8, 0.3 * o]
                mask[e, q, slot] = True
            truth[(e, o)] = (measured, length)
    return torch.from_numpy(boxes), torch.from_numpy(scores), torch.from_numpy(mask), truth


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_matches_filterpy_on_random_tracks(seed):
    boxes, scores, mask, truth = random_scene(seed)
    tau = torch.tensor([0, 1, 5])
    # filterpy has no static prior: min_speed=0
    compensator = KalmanCompensator(process_noise=Q, measurement_noise=R, velocity_variance=V0, gate=4.0, min_speed=0.0)
    out_boxes, out_scores, out_mask = compensator(boxes, scores, mask, tau, DT)
    assert out_boxes.shape == (3, 16, 5) and out_scores.shape == (3, 16) and out_mask.shape == (3, 16)
    assert out_boxes.dtype == boxes.dtype
    for (e, o), (measured, length) in truth.items():
        rows = torch.nonzero(out_mask[e] & (out_boxes[e, :, 2] - length).abs().lt(1e-9)).flatten()
        assert len(rows) == 1, f"link {e} object {o}: expected one track, got {len(rows)}"
        expected = filterpy_track(measured, int(tau[e]))
        np.testing.assert_allclose(out_boxes[e, rows[0], :2].numpy(), expected, atol=1e-5, rtol=0)
        assert out_boxes[e, rows[0], 4].item() == pytest.approx(0.3 * o)  # yaw carried
    assert int(out_mask.sum()) == len(truth)  # no spurious tracks


def test_coasting_tracks_need_max_coast():
    boxes, scores, mask, _ = random_scene(4)
    mask[:, -1, :] = False  # nothing detected in the newest frame
    tau = torch.tensor([2, 2, 2])
    strict = KalmanCompensator(process_noise=Q, measurement_noise=R, velocity_variance=V0)
    assert not strict(boxes, scores, mask, tau, DT)[2].any()
    lenient = KalmanCompensator(process_noise=Q, measurement_noise=R, velocity_variance=V0, max_coast=1)
    assert lenient(boxes, scores, mask, tau, DT)[2].sum() == 9


def test_constant_velocity_object_lands_on_its_true_position():
    k, tau, v = 4, torch.tensor([3]), torch.tensor([5.0, -2.0], dtype=torch.float64)
    centres = torch.stack([torch.tensor([1.0, 2.0], dtype=torch.float64) + v * DT * q for q in range(k)])
    boxes = torch.zeros(1, k, 1, 5, dtype=torch.float64)
    boxes[0, :, 0, :2] = centres
    out, _, m = KalmanCompensator(process_noise=1e-6, measurement_noise=1e-6)(
        boxes, torch.ones(1, k, 1), torch.ones(1, k, 1, dtype=torch.bool), tau, DT
    )
    truth = centres[-1] + v * DT * 3
    assert m[0].sum() == 1
    torch.testing.assert_close(out[0][m[0]][0, :2], truth, atol=1e-3, rtol=0)


@pytest.mark.parametrize("yaw", [0.3, 0.3 + np.pi])  # a box's yaw is defined up to pi
def test_heading_predicts_along_the_box_axis_only(yaw):
    """A car driving along its axis at 10 m/s whose detections also drift 2 m/s across it: with
    heading, the prediction keeps the along-axis motion and drops the drift; without, it extrapolates both."""
    k, tau = 3, torch.tensor([5])
    axis = torch.tensor([np.cos(0.3), np.sin(0.3)], dtype=torch.float64)
    across = torch.tensor([-axis[1], axis[0]])
    velocity = 10.0 * axis + 2.0 * across
    boxes = torch.zeros(1, k, 1, 5, dtype=torch.float64)
    boxes[0, :, 0, :2] = torch.stack([velocity * DT * q for q in range(k)])
    boxes[0, :, 0, 2:] = torch.tensor([4.5, 1.9, yaw], dtype=torch.float64)
    run = lambda heading: KalmanCompensator(process_noise=1e-6, measurement_noise=1e-6, heading=heading)(  # noqa: E731
        boxes, torch.ones(1, k, 1), torch.ones(1, k, 1, dtype=torch.bool), tau, DT)[0][0, :, :2][0]
    last = boxes[0, -1, 0, :2]
    torch.testing.assert_close(run(True), last + 10.0 * axis * DT * 5, atol=1e-3, rtol=0)
    torch.testing.assert_close(run(False), last + velocity * DT * 5, atol=1e-3, rtol=0)


def test_static_prior_keeps_noisy_parked_cars_still_and_moves_moving_ones():
    # 200 links, each with one parked car (true centre 0) and one moving at 8 m/s, detected with 0.5 m noise
    gen = torch.Generator().manual_seed(0)
    E, k, tau = 200, 3, torch.full((200,), 5)
    times = torch.arange(k, dtype=torch.float64) * DT
    parked = torch.zeros(E, k, 2, dtype=torch.float64)
    moving = torch.stack([20.0 + 8.0 * times, torch.zeros(k, dtype=torch.float64)], -1).expand(E, k, 2)
    boxes = torch.zeros(E, k, 2, 5, dtype=torch.float64)
    boxes[:, :, 0, :2], boxes[:, :, 1, :2] = parked, moving
    boxes[..., :2] += 0.5 * torch.randn(E, k, 2, 2, generator=gen, dtype=torch.float64)
    boxes[..., 2:4] = torch.tensor([4.5, 1.8], dtype=torch.float64)
    scores, mask = torch.ones(E, k, 2, dtype=torch.float64), torch.ones(E, k, 2, dtype=torch.bool)

    def errors(min_speed: float) -> tuple[Tensor, Tensor]:
        out, _, m = KalmanCompensator(min_speed=min_speed)(boxes, scores, mask, tau, DT)
        assert bool((m.sum(1) == 2).all())  # both tracks survive on every link
        centres = out[m].view(E, 2, 5)[..., :2]  # slots keep the order parked, moving
        truth_moving = torch.tensor([20.0 + 8.0 * (k - 1 + 5) * DT, 0.0], dtype=torch.float64)
        return centres[:, 0].norm(dim=-1), (centres[:, 1] - truth_moving).norm(dim=-1)

    parked_free, moving_free = errors(0.0)
    parked_prior, moving_prior = errors(3.0)
    # without the prior the noisy velocity throws parked cars metres away after tau = 1 s
    assert parked_free.median() > 1.0
    assert parked_prior.median() < 0.5 * parked_free.median()
    # the moving car (8 m/s) is still extrapolated: same predictions as without the prior
    torch.testing.assert_close(moving_prior, moving_free)
    assert moving_prior.median() < 3.0  # versus 8 m if it were left at its last detection


def test_greedy_match_takes_cheapest_pairs_first():
    inf = float("inf")
    cost = torch.tensor([[[1.0, 0.5, inf], [0.4, 2.0, inf]]])  # tracks x detections
    assert greedy_match(cost).tolist() == [[1, 0, -1]]


def test_no_parameters_and_only_late_fusion_takes_it():
    compensator = KalmanCompensator()
    assert list(compensator.parameters()) == []
    check_pairing(compensator, registry.build("fuser", {"name": "late"}))
    for fuser in ({"name": "early"}, {"name": "mean", "channels": 8}, {"name": "single", "channels": 8}):
        with pytest.raises(ConfigError, match="works on detections.*fuser=late"):
            check_pairing(compensator, registry.build("fuser", fuser))


def test_bad_inputs_and_config():
    compensator = KalmanCompensator()
    boxes, scores, mask = (
        torch.zeros(2, 3, 4, 5),
        torch.zeros(2, 3, 4),
        torch.zeros(2, 3, 4, dtype=torch.bool),
    )
    tau = torch.tensor([1, 2])
    with pytest.raises(DataError, match=r"\[E, k, D, 5\]"):
        compensator(boxes[..., :4], scores, mask, tau, DT)
    with pytest.raises(DataError, match="scores"):
        compensator(boxes, scores[:, :2], mask, tau, DT)
    with pytest.raises(DataError, match="bool"):
        compensator(boxes, scores, mask.float(), tau, DT)
    compensator(boxes, scores, mask, tau.float() + 0.5, DT)  # real ages (sensor phases) are fine
    with pytest.raises(DataError, match="finite"):
        compensator(boxes, scores, mask, torch.tensor([1.0, float("nan")]), DT)
    with pytest.raises(DataError, match="one latency per link"):
        compensator(boxes, scores, mask, tau[:1], DT)
    with pytest.raises(DataError, match="dt"):
        compensator(boxes, scores, mask, tau, 0.0)
    with pytest.raises(ConfigError, match="gate"):
        KalmanCompensator(gate=0.0)
    with pytest.raises(ConfigError, match="min_speed"):
        KalmanCompensator(min_speed=-1.0)


def _sequential_greedy_match(cost: Tensor) -> Tensor:
    """One pair per step: the cheapest remaining pair of every link (ties: lowest flat index)."""
    E, T, D = cost.shape
    match = torch.full((E, D), -1, dtype=torch.long)
    for _ in range(min(T, D)):
        value, flat = cost.reshape(E, T * D).min(dim=1)
        ok = torch.isfinite(value)
        if not bool(ok.any()):
            break
        t, d = flat // D, flat % D
        det_hit = ok[:, None] & (torch.arange(D)[None, :] == d[:, None])
        match = torch.where(det_hit, t[:, None], match)
        track_hit = ok[:, None] & (torch.arange(T)[None, :] == t[:, None])
        cost = cost.masked_fill(track_hit[:, :, None] | det_hit[:, None, :], float("inf"))
    return match


def test_greedy_match_equals_one_pair_at_a_time_greedy():
    gen = torch.Generator().manual_seed(3)
    for trial in range(400):
        E, T, D = 1 + trial % 4, trial % 13, (trial // 3) % 11
        if trial % 3 == 0:  # many exact ties
            cost = torch.randint(0, 4, (E, T, D), generator=gen).double()
        else:
            cost = torch.rand(E, T, D, generator=gen, dtype=torch.float64) * 5
        cost = cost.masked_fill(torch.rand(E, T, D, generator=gen) < 0.4, float("inf"))
        assert torch.equal(greedy_match(cost), _sequential_greedy_match(cost)), trial


def test_irregular_intervals_are_filtered_at_their_real_gaps():
    """Captures 0, 2 and 3 of a car at 5 m/s (a stream's: capture 1 was lost): with their gaps the
    prediction lands on the car; read as consecutive frames it overshoots."""
    v, captures, tau = 5.0, [0, 2, 3], torch.tensor([1])
    boxes = torch.zeros(1, 3, 1, 5, dtype=torch.float64)
    boxes[0, :, 0, 0] = torch.tensor([v * DT * c for c in captures], dtype=torch.float64)
    ones, present = torch.ones(1, 3, 1), torch.ones(1, 3, 1, dtype=torch.bool)
    filt = KalmanCompensator(process_noise=1e-6, measurement_noise=1e-6, min_speed=0.0)
    def predicted(**gaps) -> float:
        out, _, kept = filt(boxes, ones, present, tau, DT, **gaps)
        assert kept[0].sum() == 1  # one track
        return float(out[0][kept[0]][0, 0])

    with_gaps, consecutive = predicted(gaps=torch.tensor([[1, 2, 1]])), predicted()
    truth = v * DT * 4
    assert abs(with_gaps - truth) < 0.05 and consecutive - truth > 0.5


def test_memory_must_be_a_whole_number_of_messages():
    with pytest.raises(ConfigError, match="compensator.memory=-1"):
        KalmanCompensator(memory=-1)
    with pytest.raises(ConfigError, match="compensator.memory=2.5"):
        KalmanCompensator(memory=2.5)
