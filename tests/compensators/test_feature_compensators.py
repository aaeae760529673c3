"""none / ve / fase / syncnet: shapes, gradients, per-link latency, exactness at tau = 0, time modulation."""

import pytest
import torch

from latcoop.components.compensators.fase import FeatureAttentionSymbioticEstimation
from latcoop.components.compensators.none import NoCompensation
from latcoop.components.compensators.syncnet import SyncNet
from latcoop.components.compensators.ve import VanillaEstimation
from latcoop.core.errors import ConfigError, DataError
from latcoop.core.registry import REGISTRY
from latcoop.model.pairing import check_pairing

C, K = 8, 3
TAU = torch.tensor([0, 1, 2, 4])


def build(name, **kwargs):
    torch.manual_seed(0)
    args = {"channels": C, "history": K}
    if name != "none":
        args.update(hidden=6, scales=2)
    args.update(kwargs)
    return CLASSES[name](**args)


# Direct imports, so these tests do not depend on every other component importing cleanly.
CLASSES = {
    "none": NoCompensation,
    "ve": VanillaEstimation,
    "fase": FeatureAttentionSymbioticEstimation,
    "syncnet": SyncNet,
}
RECURRENT = ["ve", "fase", "syncnet"]
ALL = ["none", *RECURRENT]
# The paper's plain form (estimate = d(h) of the LSTM state) and latcoop's default residual form.
FORMS = {
    "paper": {"residual": False, "frame_differences": False, "warp": False},
    "residual": {"residual": True, "frame_differences": True, "warp": False},
    "warp": {"residual": True, "frame_differences": True, "warp": True},
    "correlation": {"residual": True, "frame_differences": True, "warp": True, "correlation": 1},
    "warp_state": {"residual": True, "frame_differences": True, "warp": True, "warp_state": True},
    "erase": {"residual": True, "frame_differences": True, "warp": True, "erase": True},
    "lstm_stride": {"residual": True, "frame_differences": True, "warp": True, "lstm_stride": 2},
    "lstm_stride_warp_state": {"residual": True, "frame_differences": True, "warp": True, "warp_state": True, "lstm_stride": 2},
}


def trained_like(module):
    """Randomise the zero-initialised last layers of the decoders, as training would move them."""
    generator = torch.Generator().manual_seed(7)
    with torch.no_grad():
        decoders = (module.decode_feature, getattr(module, "decode_attention", None), module.decode_flow, module.decode_erase)
        for decoder in decoders:
            if decoder is not None:
                decoder[-1].weight.copy_(0.3 * torch.randn(decoder[-1].weight.shape, generator=generator))
                decoder[-1].bias.copy_(0.1 * torch.randn(decoder[-1].bias.shape, generator=generator))
    return module


def test_registered_and_paired_with_the_fusers_that_have_features():
    assert REGISTRY.get("compensator", "none") is NoCompensation
    assert REGISTRY.get("compensator", "ve") is VanillaEstimation
    assert REGISTRY.get("compensator", "fase") is FeatureAttentionSymbioticEstimation
    assert REGISTRY.get("compensator", "syncnet") is SyncNet
    # (which of them read and return the fuser's attention: test_shapes)
    intermediate = [REGISTRY.build("fuser", {"name": n, "channels": C}) for n in ("mean", "disconet")]
    without_features = {  # what the detector refuses a feature estimate for, and why
        "early": "estimates features", "late": "estimates features", "single": "ignores the neighbours",
    }
    for name in ALL:
        module = build(name)
        for fuser in intermediate:
            check_pairing(module, fuser)
        for fuser_name, why in without_features.items():
            args = {"name": fuser_name} | ({"channels": C} if fuser_name == "single" else {})
            fuser = REGISTRY.build("fuser", args)
            if name == "none":  # changes nothing, so it fits every fuser
                check_pairing(module, fuser)
            else:
                with pytest.raises(ConfigError, match=why):
                    check_pairing(module, fuser)


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("with_attention", [True, False])
def test_shapes(name, with_attention, attention_net, make_inputs):
    history, ego = make_inputs(E=4, k=K, C=C, h=8, w=6)
    attention_fn = attention_net(C) if with_attention else None
    out = build(name)(history, TAU, ego, attention_fn)
    assert out.feature.shape == (4, C, 8, 6)
    assert out.losses == {}
    if with_attention and name in ("fase", "syncnet"):
        assert out.attention.shape == (4, 1, 8, 6)
    else:
        assert out.attention is None


@pytest.mark.parametrize("name", ALL)
def test_no_links_is_fine(name, attention_net, make_inputs):
    history, ego = make_inputs(E=0, k=K, C=C)
    out = build(name)(history, torch.zeros(0, dtype=torch.long), ego, attention_net(C))
    assert out.feature.shape == (0, C, 8, 8)


@pytest.mark.parametrize("name", RECURRENT)
@pytest.mark.parametrize("form", FORMS)
def test_gradients_reach_every_parameter(name, form, attention_net, make_inputs):
    module = build(name, time_modulation=True, **FORMS[form]) if name != "fase" else build(name, **FORMS[form])
    trained_like(module)  # a zero last layer passes no gradient to the layers below it
    history, ego = make_inputs()
    attention = attention_net(C)
    out = module(history, torch.tensor([1, 2, 3, 0]), ego, attention)
    loss = out.feature.square().mean() + (out.attention.square().mean() if out.attention is not None else 0)
    loss.backward()
    missing = [n for n, p in module.named_parameters() if p.grad is None or not p.grad.abs().sum() > 0]
    assert not missing, f"no gradient for {missing}"
    if module.symbiotic:  # the fuser's attention net is trained through FASE too
        assert attention.conv.weight.grad is not None


@pytest.mark.parametrize("name", ALL)
def test_tau_zero_returns_newest_exactly(name, attention_net, make_inputs):
    history, ego = make_inputs()
    attention_fn = attention_net(C)
    for tau in (torch.zeros(4, dtype=torch.long), TAU):
        out = build(name)(history, tau, ego, attention_fn)
        zero = tau == 0
        assert torch.equal(out.feature[zero], history[zero, -1])
        if out.attention is not None:
            assert torch.equal(out.attention[zero], attention_fn(ego, history[:, -1])[zero])


@pytest.mark.parametrize("name", RECURRENT)
@pytest.mark.parametrize("with_attention", [True, False])
def test_per_link_tau_equals_links_one_by_one(name, with_attention, attention_net, make_inputs):
    module = build(name, time_modulation=True)
    history, ego = make_inputs()
    attention_fn = attention_net(C) if with_attention else None
    batched = module(history, TAU, ego, attention_fn)
    for e in range(4):
        single = module(history[e : e + 1], TAU[e : e + 1], ego[e : e + 1], attention_fn)
        torch.testing.assert_close(batched.feature[e : e + 1], single.feature, atol=1e-6, rtol=1e-5)
        if batched.attention is not None:
            torch.testing.assert_close(batched.attention[e : e + 1], single.attention, atol=1e-6, rtol=1e-5)


@pytest.mark.parametrize("name", RECURRENT)
def test_each_link_costs_only_its_own_tau(name, make_inputs):
    """A link with latency tau runs k + tau - 1 LSTM steps (none for tau = 0), whatever the batch's
    largest tau: the rolled links shrink instead of every link rolling to the maximum."""
    module = build(name)
    history, ego = make_inputs()
    rows = []
    module.cell_feature.register_forward_hook(lambda _m, args, _out: rows.append(args[0].shape[0]))
    module(history, TAU, ego)
    assert sum(rows) == sum(K + int(t) - 1 for t in TAU if t > 0)
    assert len(rows) == K + int(TAU.max()) - 1


@pytest.mark.parametrize("name", RECURRENT)
@pytest.mark.parametrize("with_attention", [True, False])
@pytest.mark.parametrize("form", ["residual", "warp", "erase"])
def test_residual_form_starts_equal_to_none(name, with_attention, form, attention_net, make_inputs):
    """Untrained, a residual (or warping) compensator returns the newest received map (and its attention) exactly."""
    module = build(name, time_modulation=True, **FORMS[form])
    history, ego = make_inputs()
    attention_fn = attention_net(C) if with_attention else None
    out = module(history, TAU, ego, attention_fn)
    assert torch.equal(out.feature, history[:, -1])
    if out.attention is not None:
        assert torch.equal(out.attention, attention_fn(ego, history[:, -1]))
    assert torch.equal(out.estimate, history[:, -1])  # before modulation as well
    # and training changes it: the zero layer gets a gradient
    (out.feature - history[:, -1] - 1.0).square().mean().backward()
    assert module.decode_feature[-1].weight.grad.abs().sum() > 0


@pytest.mark.parametrize("name", RECURRENT)
@pytest.mark.parametrize("with_attention", [True, False])
def test_warp_moves_the_newest_map_along_the_composed_flow(name, with_attention, attention_net, make_inputs):
    """A constant flow of one cell per frame (its decoder forced) moves the newest map (and its
    attention) by exactly tau cells: the per-step flows compose, and nothing else changes it."""
    module = build(name, **FORMS["warp"], max_flow=2.0, time_modulation=False)  # no blend with the stale map
    with torch.no_grad():  # step = 2 tanh(b) = -1 cell in x: the estimate at p reads p - 1
        module.decode_flow[-1].bias.copy_(torch.tensor([float(torch.atanh(torch.tensor(-0.5))), 0.0]))
    history, ego = make_inputs()
    attention_fn = attention_net(C) if with_attention else None
    out = module(history, TAU, ego, attention_fn)
    newest_attention = attention_fn(ego, history[:, -1]) if with_attention else None
    for e, tau in enumerate(TAU.tolist()):
        for got, newest in ((out.feature, history[:, -1]), (out.attention, newest_attention)):
            if got is None:
                continue
            expected = torch.zeros_like(newest[e])
            expected[..., tau:] = newest[e][..., : newest.shape[-1] - tau]  # moved +tau cells in x, zeros enter
            torch.testing.assert_close(got[e], expected, atol=1e-5, rtol=1e-5)


def test_warp_needs_a_positive_max_flow():
    from latcoop.core.errors import ConfigError

    with pytest.raises(ConfigError, match="max_flow"):
        build("ve", warp=True, max_flow=0.0)


@pytest.mark.parametrize("bias, low, high", [(-2.0, 0.0, 0.3), (0.0, 0.3, 0.7)])
def test_confidence_starts_at_its_bias(bias, low, high, attention_net, make_inputs):
    module = trained_like(build("syncnet", confidence_bias=bias))
    history, ego = make_inputs()
    out = module(history, torch.tensor([1, 2, 3, 4]), ego, attention_net(C))
    assert out.confidence.shape == (4, 1, 8, 8) and low < out.confidence.mean().item() < high


def bilinear(maps, flow, border=False):
    """maps [1, c, h, w] read at p + flow(p) (flow [1, 2, h, w], cells), by explicit bilinear weights:
    zeros outside the map, or the source point clamped to the map (``border``)."""
    _, c, h, w = maps.shape
    ys, xs = torch.meshgrid(torch.arange(h, dtype=maps.dtype), torch.arange(w, dtype=maps.dtype), indexing="ij")
    sx, sy = xs + flow[0, 0], ys + flow[0, 1]
    if border:
        sx, sy = sx.clamp(0, w - 1), sy.clamp(0, h - 1)
    x0, y0 = sx.floor(), sy.floor()
    out = torch.zeros_like(maps)
    for dx in (0, 1):
        for dy in (0, 1):
            cx, cy = x0 + dx, y0 + dy
            weight = (1 - (sx - cx).abs()) * (1 - (sy - cy).abs())
            valid = (cx >= 0) & (cx < w) & (cy >= 0) & (cy < h)
            value = maps[0][:, cy.clamp(0, h - 1).long(), cx.clamp(0, w - 1).long()]
            out[0] += torch.where(valid, weight, torch.zeros_like(weight)) * value
    return out


def cost_volume(a, b, radius):
    """[1, (2r+1)^2, h, w], cell by cell: cosine of a(p) and b(p - d), 0 where p - d leaves the map."""
    _, _, h, w = a.shape
    out = torch.zeros(1, (2 * radius + 1) ** 2, h, w, dtype=a.dtype)
    channel = 0
    for dy in range(-radius, radius + 1):
        for dx in range(-radius, radius + 1):
            for y in range(h):
                for x in range(w):
                    if 0 <= y - dy < h and 0 <= x - dx < w:
                        out[0, channel, y, x] = torch.cosine_similarity(
                            a[0, :, y, x], b[0, :, y - dy, x - dx], dim=0, eps=1e-6
                        )
            channel += 1
    return out


def reference_algorithm_1(module, history, tau, ego, attention_fn):
    """One link at a time, literally: warm up on k frames, tau-1 feedback steps, read out, modulate.

    Residual form: each read-out adds d(h) to the previous estimate (the newest frame first);
    frame differences: the input also carries the change from the previous frame (zero at first);
    warp: each read-out also moves the newest map along the flow so far composed with this step's
    flow, and adds d(h) to that; erase: the moved feature map is first multiplied by
    1 - clamp(d_E(h), 0, 1); lstm_stride: the cells read the input average-pooled by the stride, each
    decoder's hidden layer is upsampled (bilinear) before its last conv, and warp_state moves the
    states along the step's flow pooled and counted in coarse cells.
    """
    features, attentions = [], []
    symbiotic = module.symbiotic and attention_fn is not None

    def inputs(f, f_prev, w):
        parts = [f]
        if module.frame_differences:
            parts.append(f - f_prev if f_prev is not None else torch.zeros_like(f))
        if module.correlation:
            r = module.correlation
            parts.append(cost_volume(f, f_prev, r) if f_prev is not None else torch.zeros(1, (2 * r + 1) ** 2, *f.shape[-2:]))
        if module.symbiotic:
            parts.append(w if symbiotic else torch.zeros_like(f[:, :1]))
        return torch.cat(parts, 1)

    stride, size = module.lstm_stride, history.shape[-2:]

    def coarse(x):
        return x if stride == 1 else torch.nn.functional.avg_pool2d(x, stride, ceil_mode=True)

    def decode(decoder, h):
        body = decoder[:-1](h)
        if stride > 1:
            body = torch.nn.functional.interpolate(body, size=size, mode="bilinear", align_corners=False)
        return decoder[-1](body)

    def read(decoder, h, previous, moved=None):
        if moved is not None:
            return moved + decode(decoder, h)
        return previous + decode(decoder, h) if module.residual else decode(decoder, h)

    def flow_after(h, total):
        step = module.max_flow * torch.tanh(decode(module.decode_flow, h))
        return step, step if total is None else step + bilinear(total, step, border=True)

    def erased(moved, h):
        return moved if module.decode_erase is None else moved * (1 - decode(module.decode_erase, h).clamp(0, 1))

    def follow(state, step):  # warp_state: the LSTM state moves along the step's flow (in its own cells)
        if state is None or not module.warp_state:
            return state
        step = coarse(step) / stride
        return bilinear(state[0], step, border=True), bilinear(state[1], step, border=True)

    for e in range(history.shape[0]):
        frames = history[e : e + 1]
        t = int(tau[e])
        if attention_fn is not None:
            received_w = [attention_fn(ego[e : e + 1], frames[:, q]) for q in range(frames.shape[1])]
        else:
            received_w = [torch.zeros_like(frames[:, q, :1]) for q in range(frames.shape[1])]
        if t == 0:
            features.append(frames[:, -1])
            attentions.append(received_w[-1])
            continue
        sf = sw = None
        for q in range(frames.shape[1]):
            previous = frames[:, q - 1] if q else None
            x = coarse(inputs(frames[:, q], previous, received_w[q]))
            sf = module.cell_feature(x, sf)
            sw = module.cell_attention(x, sw) if symbiotic else None
        total = step = moved_f = moved_w = None
        if module.warp:
            step, total = flow_after(sf[0], None)
            moved_f, moved_w = erased(bilinear(frames[:, -1], total), sf[0]), bilinear(received_w[-1], total)
        f_est, f_prev = read(module.decode_feature, sf[0], frames[:, -1], moved_f), frames[:, -1]
        w_est = read(module.decode_attention, sw[0], received_w[-1], moved_w) if symbiotic else None
        for _ in range(t - 1):
            if module.warp:
                sf, sw = follow(sf, step), follow(sw, step)
            x = coarse(inputs(f_est, f_prev, w_est))
            sf = module.cell_feature(x, sf)
            sw = module.cell_attention(x, sw) if symbiotic else None
            if module.warp:
                step, total = flow_after(sf[0], total)
                moved_f, moved_w = erased(bilinear(frames[:, -1], total), sf[0]), bilinear(received_w[-1], total)
            f_prev, f_est = f_est, read(module.decode_feature, sf[0], f_est, moved_f)
            w_est = read(module.decode_attention, sw[0], w_est, moved_w) if symbiotic else None
        if module.time_modulation:
            f_est = module.modulate_feature(f_est, frames[:, -1], tau[e : e + 1])
            if symbiotic:
                w_est = module.modulate_attention(w_est, received_w[-1], tau[e : e + 1])
        features.append(f_est)
        attentions.append(w_est)
    attention = torch.cat(attentions) if symbiotic else None
    return torch.cat(features), attention


@pytest.mark.parametrize("name", RECURRENT)
@pytest.mark.parametrize("time_modulation", [False, True])
@pytest.mark.parametrize("with_attention", [True, False])
@pytest.mark.parametrize("form", FORMS)
def test_matches_a_literal_algorithm_1(name, time_modulation, with_attention, form, attention_net, make_inputs):
    module = trained_like(build(name, time_modulation=time_modulation, **FORMS[form]))
    history, ego = make_inputs(seed=3)
    attention_fn = attention_net(C) if with_attention else None
    out = module(history, TAU, ego, attention_fn)
    with torch.no_grad():
        feature, attention = reference_algorithm_1(module, history, TAU, ego, attention_fn)
    torch.testing.assert_close(out.feature, feature, atol=1e-6, rtol=1e-5)
    if attention is not None:
        torch.testing.assert_close(out.attention, attention, atol=1e-6, rtol=1e-5)
    else:
        assert out.attention is None


@pytest.mark.parametrize("name", ["ve", "syncnet"])
def test_zero_confidence_returns_raw_newest(name, attention_net, make_inputs):
    """Force M = sigmoid(-inf) = 0 through the modulation's last bias: output = newest received."""
    module = build(name, time_modulation=True)
    with torch.no_grad():
        for tm in (module.modulate_feature, getattr(module, "modulate_attention", None)):
            if tm is not None:
                tm.net[-1].weight.zero_()
                tm.net[-1].bias.fill_(float("-inf"))
    history, ego = make_inputs()
    attention_fn = attention_net(C)
    out = module(history, TAU, ego, attention_fn)
    assert torch.equal(out.feature, history[:, -1])
    if out.attention is not None:
        assert torch.equal(out.attention, attention_fn(ego, history[:, -1]))


def test_time_modulation_reads_the_latency(make_inputs):
    module = build("syncnet")
    history, ego = make_inputs()
    estimate = torch.randn(4, C, 8, 8)
    a = module.modulate_feature.confidence_logits(estimate, history[:, -1], torch.tensor([1, 1, 1, 1]))
    b = module.modulate_feature.confidence_logits(estimate, history[:, -1], torch.tensor([9, 9, 9, 9]))
    assert not torch.allclose(a, b)


def test_syncnet_defaults_to_time_modulation_and_fase_not():
    assert build("syncnet").modulate_feature is not None
    assert build("fase").modulate_feature is None
    assert build("ve").modulate_feature is None


def test_syncnet_without_time_modulation_is_fase_exactly(attention_net, make_inputs):
    """Table 1's rows E and F differ only by time modulation: without it SyncNet builds FASE's
    modules from the same initialisation and returns the same estimate (so a `syncnet
    time_modulation=false` run repeats FASE's run of that seed)."""
    fase, syncnet = trained_like(build("fase")), trained_like(build("syncnet", time_modulation=False))
    assert fase.state_dict().keys() == syncnet.state_dict().keys()
    assert all(torch.equal(fase.state_dict()[k], syncnet.state_dict()[k]) for k in fase.state_dict())
    history, ego = make_inputs()
    attention_fn = attention_net(C)
    a, b = fase(history, TAU, ego, attention_fn), syncnet(history, TAU, ego, attention_fn)
    assert torch.equal(a.feature, b.feature) and torch.equal(a.attention, b.attention)
    assert not torch.equal(a.feature, trained_like(build("syncnet"))(history, TAU, ego, attention_fn).feature)


@pytest.mark.parametrize("name", ["fase", "syncnet"])
def test_own_squeeze_per_branch(name, attention_net, make_inputs):
    """shared_squeeze=false gives the attention branch its own 1x1 squeeze of e: the default (shared)
    has none, and at tau = 1 the feature estimate never reads it while the attention estimate does."""
    assert build(name, input_width=4).squeeze_attention is None
    module = trained_like(build(name, input_width=4, shared_squeeze=False))
    own = module.squeeze_attention[0]
    assert own.weight.shape == module.squeeze[0].weight.shape and own.weight is not module.squeeze[0].weight
    history, ego = make_inputs()
    tau = torch.ones(history.shape[0], dtype=torch.long)
    out = module(history, tau, ego, attention_net(C))
    feature_grad = torch.autograd.grad(out.feature.square().sum(), own.weight, allow_unused=True)[0]
    assert feature_grad is None or not feature_grad.any()
    assert torch.autograd.grad(out.attention.square().sum(), own.weight)[0].abs().sum() > 0


@pytest.mark.parametrize("input_width", [0, 4])
@pytest.mark.parametrize("name", ["fase", "syncnet"])
def test_feature_branch_may_leave_the_attention_input_to_the_attention_branch(name, input_width, attention_net, make_inputs):
    """feature_reads_attention=false: the feature estimate does not depend on the attention W(t)
    at all (another attention network leaves it unchanged), while the attention estimate does; by
    default (the paper's form) both branches read W, so the feature estimate changes too."""
    history, ego = make_inputs()
    torch.manual_seed(0)
    first, second = attention_net(C), attention_net(C)
    for reads in (True, False):
        module = trained_like(build(name, input_width=input_width, feature_reads_attention=reads))
        a, b = module(history, TAU, ego, first), module(history, TAU, ego, second)
        assert not torch.allclose(a.attention[TAU > 0], b.attention[TAU > 0])
        assert torch.equal(a.feature, b.feature) != reads


def test_parameter_count_is_small():
    """The release's compensator had ~15M parameters; ours at C=64, hidden 64, 3 scales stays ~2M
    in the paper's form and ~2.8M with frame differences (the LSTM reads twice the channels)."""
    paper = SyncNet(channels=64, history=3, **FORMS["paper"])
    assert sum(p.numel() for p in paper.parameters()) < 2_000_000
    assert sum(p.numel() for p in SyncNet(channels=64, history=3).parameters()) < 3_000_000


@pytest.mark.parametrize("name", ALL)
def test_bad_inputs_raise_clear_data_errors(name, make_inputs):
    module = build(name)
    history, ego = make_inputs()
    with pytest.raises(DataError, match=r"\[E, k, C, h, w\]"):
        module(history[0], TAU, ego)
    with pytest.raises(DataError, match="channels"):
        module(history[:, :, :4], TAU, ego[:, :4])
    with pytest.raises(DataError, match="history=3"):
        module(history[:, :2], TAU, ego)
    with pytest.raises(DataError, match="ego"):
        module(history, TAU, ego[:2])
    with pytest.raises(DataError, match="one latency per link"):
        module(history, TAU[:2], ego)
    if getattr(module, "real_age", False):  # real-valued ages (sensor phases) are its input; nan is not
        module(history, TAU.float() + 0.4, ego)
        with pytest.raises(DataError, match="finite"):
            module(history, torch.full_like(TAU, float("nan"), dtype=torch.float32), ego)
    else:
        with pytest.raises(DataError, match="integer"):
            module(history, TAU.float(), ego)
    with pytest.raises(DataError, match=">= 0"):
        module(history, -TAU - 1, ego)


def test_warp_state_needs_warp():
    from latcoop.core.errors import ConfigError

    with pytest.raises(ConfigError, match="warp_state=true .* needs compensator.warp=true"):
        build("ve", warp=False, warp_state=True)


def test_erase_needs_warp():
    with pytest.raises(ConfigError, match="erase=true .* needs compensator.warp=true"):
        build("syncnet", warp=False, erase=True)


def test_a_full_erase_gate_clears_the_moved_map(make_inputs):
    """Gate 0 everywhere (d_E = 1) and no change: every link with tau >= 1 gets an all-zero estimate."""
    module = build("ve", erase=True)
    with torch.no_grad():
        module.decode_erase[-1].bias.fill_(1.0)
    history, ego = make_inputs(seed=3)
    out = module(history, TAU, ego)
    moved = TAU >= 1
    assert torch.count_nonzero(out.feature[moved]) == 0
    torch.testing.assert_close(out.feature[~moved], history[~moved, -1])


@pytest.mark.parametrize("name", RECURRENT)
def test_lstm_stride_runs_the_cells_on_the_coarse_grid_and_decodes_on_the_fine_one(name, attention_net, make_inputs):
    """lstm_stride=2 on a 7 x 7 map: the cells see 4 x 4 states (ceil), the estimate keeps 7 x 7, it
    starts equal to the newest map, and a trained-like one still differs from the stride-1 one."""
    seen = []
    module = build(name, lstm_stride=2, input_width=4, erase=True)
    module.cell_feature.register_forward_hook(lambda _m, inputs, _out: seen.append(tuple(inputs[0].shape[-2:])))
    history, ego = make_inputs(E=4, h=7, w=7, seed=5)
    out = module(history, TAU, ego, attention_net(C))
    assert set(seen) == {(4, 4)}
    assert out.feature.shape == history[:, -1].shape
    torch.testing.assert_close(out.feature, history[:, -1])  # zero-initialised decoders: the identity
    fine = trained_like(build(name, input_width=4, erase=True))
    coarse = trained_like(build(name, lstm_stride=2, input_width=4, erase=True))
    late = TAU > 0
    assert not torch.allclose(fine(history, TAU, ego, attention_net(C)).feature[late],
                              coarse(history, TAU, ego, attention_net(C)).feature[late])


def test_lstm_stride_must_be_positive():
    with pytest.raises(ConfigError, match="compensator.lstm_stride=0"):
        build("syncnet", lstm_stride=0)
