"""``syncnet_direct``: direct's one pass estimates F and W, then the paper's time modulation blends both."""

import pytest
import torch
from test_learning import K as BLOB_K
from test_learning import fit_and_score

from latcoop.components.compensators.none import NoCompensation
from latcoop.components.compensators.syncnet_direct import SyncNetDirect
from latcoop.core.errors import DataError
from latcoop.core.registry import REGISTRY

C, K = 8, 3
TAU = torch.tensor([0, 1, 4, 10])


def build(**kwargs) -> SyncNetDirect:
    torch.manual_seed(0)
    return SyncNetDirect(**{"channels": C, "history": K, "width": 8, "levels": 2, **kwargs})


def trained_like(module: SyncNetDirect) -> SyncNetDirect:
    """Non-zero outputs and a confidence away from its bias, as training would leave them."""
    torch.nn.init.normal_(module.out.weight, std=0.3)
    for tm in (module.modulate_feature, module.modulate_attention):
        if tm is not None:
            torch.nn.init.normal_(tm.net[-1].weight, std=0.3)
    return module


def test_registered():
    assert REGISTRY.get("compensator", "syncnet_direct") is SyncNetDirect


@pytest.mark.parametrize("with_attention", [True, False])
def test_starts_equal_to_none(with_attention, attention_net, make_inputs):
    """Zero outputs: the estimate is the stale map, so any confidence M blends it with itself."""
    history, ego = make_inputs(E=4, k=K, C=C, h=16, w=16)
    attention_fn = attention_net(C) if with_attention else None
    out = build()(history, TAU, ego, attention_fn)
    assert torch.allclose(out.feature, NoCompensation(C, K)(history, TAU, ego).feature, atol=1e-6)
    if with_attention:
        assert torch.allclose(out.attention, attention_fn(ego, history[:, -1]), atol=1e-6)
    else:
        assert out.attention is None


def test_tau_zero_returns_newest_and_its_attention_exactly(attention_net, make_inputs):
    history, ego = make_inputs(E=3, k=K, C=C, h=8, w=8)
    attention_fn = attention_net(C)
    module = trained_like(build())
    out = module(history, torch.tensor([0, 3, 0]), ego, attention_fn)
    assert torch.equal(out.feature[[0, 2]], history[[0, 2], -1])
    assert torch.equal(out.attention[[0, 2]], attention_fn(ego, history[:, -1])[[0, 2]])
    assert not torch.allclose(out.feature[1], history[1, -1])
    assert torch.equal(out.estimate[[0, 2]], history[[0, 2], -1]) and torch.all(out.flow[[0, 2]] == 0)


def test_time_modulation_blends_estimate_and_newest_by_the_confidence(attention_net, make_inputs):
    """out = newest + M (estimate - newest), with the estimate and M it reports (the aux loss reads them)."""
    history, ego = make_inputs(E=4, k=K, C=C, h=8, w=8)
    out = trained_like(build())(history, TAU, ego, attention_net(C))
    newest = history[:, -1]
    assert out.confidence.shape == (4, 1, 8, 8) and 0 < out.confidence.min() and out.confidence.max() < 1
    late = TAU > 0
    expected = newest + out.confidence * (out.estimate - newest)
    assert torch.allclose(out.feature[late], expected[late], atol=1e-5)
    assert not torch.allclose(out.feature[late], out.estimate[late])


def test_without_time_modulation_the_estimate_is_the_output(attention_net, make_inputs):
    history, ego = make_inputs(E=4, k=K, C=C, h=8, w=8)
    out = trained_like(build(time_modulation=False))(history, TAU, ego, attention_net(C))
    assert out.estimate is None and out.confidence is None
    assert not torch.allclose(out.feature[1:], history[1:, -1])


def test_the_attention_moves_with_the_traffic(attention_net, make_inputs):
    """A velocity of 1 cell per frame in x and no change: at tau = 4 the estimated W at column x is
    the newest received W at x + 4 (interior columns), as the feature is."""
    history, ego = make_inputs(E=2, k=K, C=C, h=12, w=12)
    attention_fn = attention_net(C)
    module = build(time_modulation=False, erase=False)
    with torch.no_grad():
        module.out.weight.zero_()
        module.out.bias.zero_()
        module.out.bias[C] = float(torch.atanh(torch.tensor(0.5)))  # max_flow 2 x 0.5 = 1 cell per frame
    out = module(history, torch.tensor([4, 1]), ego, attention_fn)
    newest_w = attention_fn(ego, history[:, -1])
    assert torch.allclose(out.attention[0, :, :, :-4], newest_w[0, :, :, 4:], atol=1e-5)
    assert torch.allclose(out.feature[0, :, :, :-4], history[0, -1, :, :, 4:], atol=1e-5)
    assert torch.allclose(out.attention[1, :, :, :-1], newest_w[1, :, :, 1:], atol=1e-5)


def test_the_received_attention_is_read(attention_net, make_inputs):
    """Symbiotic: changing the fuser's attention network changes the feature estimate."""
    history, ego = make_inputs(E=2, k=K, C=C, h=8, w=8)
    module = trained_like(build())
    one = module(history, torch.tensor([2, 5]), ego, attention_net(C)).feature
    torch.manual_seed(7)
    other = module(history, torch.tensor([2, 5]), ego, attention_net(C)).feature
    assert not torch.allclose(one, other)


def test_links_do_not_influence_each_other(attention_net, make_inputs):
    history, ego = make_inputs(E=4, k=K, C=C, h=8, w=8)
    attention_fn = attention_net(C)
    module = trained_like(build())
    together = module(history, TAU, ego, attention_fn)
    for i in range(4):
        alone = module(history[i : i + 1], TAU[i : i + 1], ego[i : i + 1], attention_fn)
        assert torch.allclose(together.feature[i], alone.feature[0], atol=1e-5)
        assert torch.allclose(together.attention[i], alone.attention[0], atol=1e-5)


def test_gradients_reach_every_parameter(attention_net, make_inputs):
    history, ego = make_inputs(E=3, k=K, C=C, h=8, w=8)
    module = trained_like(build())
    out = module(history, torch.tensor([1, 3, 6]), ego, attention_net(C))
    (out.feature.square().mean() + out.attention.square().mean()).backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in module.parameters())


def test_no_links(attention_net, make_inputs):
    history, ego = make_inputs(E=0, k=K, C=C, h=8, w=8)
    out = build()(history, torch.zeros(0, dtype=torch.long), ego, attention_net(C))
    assert out.feature.shape == (0, C, 8, 8) and out.attention.shape == (0, 1, 8, 8)


def test_bad_shapes_name_the_component(make_inputs):
    history, ego = make_inputs(E=2, k=K, C=C, h=8, w=8)
    with pytest.raises(DataError, match="'syncnet_direct'.*history"):
        build()(history[:, :2], torch.tensor([1, 1]), ego)


def test_learns_to_move_the_blob():
    """test_learning's blob moving 1 cell per frame: 100 steps beat none by half, time modulation on
    (with the auxiliary loss on the estimate, as the detector's)."""
    torch.manual_seed(0)
    model = SyncNetDirect(channels=1, history=BLOB_K, width=8, levels=2, ego=False, modulation_hidden=4)
    mse, mse_none = fit_and_score(model, estimate_loss=True)
    assert mse < 0.5 * mse_none, (mse, mse_none)
