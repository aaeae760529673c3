"""``direct``: one U-Net pass per link; starts equal to none, moves along tau x velocity, erases, learns."""

import pytest
import torch
from test_learning import K as BLOB_K
from test_learning import fit_and_score

from latcoop.components.compensators.direct import DirectEstimation
from latcoop.components.compensators.none import NoCompensation
from latcoop.core.errors import ConfigError, DataError
from latcoop.core.registry import REGISTRY

C, K = 8, 3


def build(**kwargs) -> DirectEstimation:
    torch.manual_seed(0)
    return DirectEstimation(**{"channels": C, "history": K, "width": 8, "levels": 2, **kwargs})


def set_output(module: DirectEstimation, change: float = 0.0, velocity=(0.0, 0.0), gate: float = 0.0) -> None:
    """Constant outputs through the last layer's bias (weights zero): change, velocity logits, gate."""
    with torch.no_grad():
        module.out.weight.zero_()
        module.out.bias[:C] = change
        module.out.bias[C : C + 2] = torch.tensor(velocity)
        module.out.bias[C + 2] = gate


def test_registered():
    assert REGISTRY.get("compensator", "direct") is DirectEstimation


@pytest.mark.parametrize("ego", [True, False])
def test_starts_equal_to_none(ego, make_inputs):
    history, ego_map = make_inputs(E=4, k=K, C=C, h=16, w=16)
    tau = torch.tensor([0, 1, 4, 10])
    out = build(ego=ego)(history, tau, ego_map)
    assert torch.equal(out.feature, NoCompensation(C, K)(history, tau, ego_map).feature)


def test_tau_zero_returns_newest_exactly_after_training(make_inputs):
    history, ego = make_inputs(E=3, k=K, C=C, h=16, w=16)
    module = build()
    torch.nn.init.normal_(module.out.weight, std=0.3)  # as training would move it
    out = module(history, torch.tensor([0, 3, 0]), ego).feature
    assert torch.equal(out[[0, 2]], history[[0, 2], -1])
    assert not torch.allclose(out[1], history[1, -1])


def test_moves_along_tau_times_the_velocity(make_inputs):
    """velocity logit atanh(0.5) with max_flow 2 = 1 cell per frame in x: at tau = 3 the estimate at
    column x reads the newest map at x + 3 (a shift, checked against slicing on interior columns)."""
    history, ego = make_inputs(E=2, k=K, C=C, h=12, w=12)
    module = build(max_flow=2.0)
    set_output(module, velocity=(float(torch.atanh(torch.tensor(0.5))), 0.0))
    out = module(history, torch.tensor([3, 1]), ego)
    newest = history[:, -1]
    assert torch.allclose(out.feature[0, :, :, :-3], newest[0, :, :, 3:], atol=1e-5)
    assert torch.allclose(out.feature[1, :, :, :-1], newest[1, :, :, 1:], atol=1e-5)
    assert torch.allclose(out.flow[:, 0, 0, 0], torch.tensor([3.0, 1.0]))


def test_a_full_erase_gate_leaves_only_the_change(make_inputs):
    history, ego = make_inputs(E=2, k=K, C=C, h=8, w=8)
    module = build()
    set_output(module, change=0.25, gate=1.0)
    out = module(history, torch.tensor([2, 5]), ego).feature
    assert torch.allclose(out, torch.full_like(out, 0.25))
    module.erase = False  # without the gate the moved (here: unmoved) map stays
    assert torch.allclose(module(history, torch.tensor([2, 5]), ego).feature, history[:, -1] + 0.25)


def test_links_do_not_influence_each_other(make_inputs):
    history, ego = make_inputs(E=4, k=K, C=C, h=8, w=8)
    module = build()
    torch.nn.init.normal_(module.out.weight, std=0.3)
    tau = torch.tensor([1, 2, 5, 0])
    together = module(history, tau, ego).feature
    alone = torch.cat([module(history[i : i + 1], tau[i : i + 1], ego[i : i + 1]).feature for i in range(4)])
    assert torch.allclose(together, alone, atol=1e-5)


def test_gradients_reach_every_parameter(make_inputs):
    history, ego = make_inputs(E=3, k=K, C=C, h=8, w=8)
    module = build()
    torch.nn.init.normal_(module.out.weight, std=0.1)
    module(history, torch.tensor([1, 3, 6]), ego).feature.square().mean().backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in module.parameters())


def test_no_links_and_odd_grids(make_inputs):
    history, ego = make_inputs(E=0, k=K, C=C, h=8, w=8)
    assert build()(history, torch.zeros(0, dtype=torch.long), ego).feature.shape == (0, C, 8, 8)
    history, ego = make_inputs(E=2, k=K, C=C, h=13, w=11)
    assert build(levels=3)(history, torch.tensor([1, 2]), ego).feature.shape == (2, C, 13, 11)


@pytest.mark.parametrize("key, value, said", [("width", 0, "width=0"), ("levels", -1, "levels=-1"), ("max_flow", 0.0, "max_flow=0.0")])
def test_bad_config_is_one_line(key, value, said):
    with pytest.raises(ConfigError, match=said):
        build(**{key: value})


def test_bad_shapes_are_data_errors(make_inputs):
    history, ego = make_inputs(E=2, k=K, C=C, h=8, w=8)
    with pytest.raises(DataError, match="history"):
        build()(history[:, :2], torch.tensor([1, 1]), ego)


def test_learns_to_move_the_blob():
    """A blob moving 1 cell per frame (test_learning's world): 100 steps beat none by half."""
    torch.manual_seed(0)
    mse, mse_none = fit_and_score(DirectEstimation(channels=1, history=BLOB_K, width=8, levels=2, ego=False))
    assert mse < 0.5 * mse_none, (mse, mse_none)
