"""The detector wires every fuser (and every compensator with DiscoNet) on random batches."""

from __future__ import annotations

import pytest
import torch
from helpers import compose_config

from latcoop.cli.main import config_groups
from latcoop.core.errors import ConfigError
from latcoop.run.build import build_datamodule, build_model

BASE = ["data=random", "data.grid.cell=2.0", "data.batch_size=3"]


def first_batch(cfg):
    datamodule = build_datamodule(cfg)
    return next(iter(datamodule.train_dataloader()))


def train_step(model, batch) -> dict:
    out = model(batch)
    losses = model._losses(batch, out)
    losses["loss"].backward()
    return losses


@pytest.mark.parametrize("fuser", config_groups()["fuser"])
def test_every_fuser_trains_and_detects(fuser, tmp_path):
    cfg = compose_config([*BASE, f"fuser={fuser}"], tmp_path)
    model = build_model(cfg)
    batch = first_batch(cfg)
    losses = train_step(model, batch)
    assert torch.isfinite(losses["loss"])
    model.eval()
    with torch.no_grad():
        detections = model.detect(batch)
    assert detections.boxes.shape[0] == batch.batch_size and detections.boxes.shape[-1] == 5


@pytest.mark.parametrize("compensator", [c for c in config_groups()["compensator"] if c != "kalman"])
def test_every_feature_compensator_trains_with_disconet(compensator, tmp_path):
    cfg = compose_config([*BASE, "fuser=disconet", f"compensator={compensator}", "channel=fixed", "channel.tau=2"], tmp_path)
    model = build_model(cfg)
    losses = train_step(model, first_batch(cfg))
    assert torch.isfinite(losses["loss"])
    trainable = [p for p in model.compensator.parameters() if p.requires_grad]
    if trainable:
        assert "feature" in losses  # supervision from the neighbours' true current frames
        assert all(p.grad is not None for p in trainable), "a compensator parameter got no gradient"


def test_kalman_needs_late_fusion(tmp_path):
    with pytest.raises(ConfigError, match="fuser=late"):
        build_model(compose_config([*BASE, "fuser=disconet", "compensator=kalman"], tmp_path))
    model = build_model(compose_config([*BASE, "fuser=late", "compensator=kalman"], tmp_path))
    model.eval()
    cfg = compose_config([*BASE, "fuser=late", "compensator=kalman"], tmp_path)
    with torch.no_grad():
        assert model.detect(first_batch(cfg)).boxes.shape[-1] == 5


@pytest.mark.parametrize(("compensator", "frames"), [("none", 1), ("ve", 3)])
def test_batch_is_processed_in_one_encoder_call(compensator, frames, tmp_path):
    """No Python loop over samples or agents: the encoder runs once per forward pass, on the ego
    frames plus the received frames the compensator reads (only the newest for `none`)."""
    cfg = compose_config([*BASE, "fuser=disconet", f"compensator={compensator}", "channel=fixed", "channel.tau=2"], tmp_path)
    model = build_model(cfg)
    batch = first_batch(cfg)
    calls = []
    model.encoder.register_forward_hook(lambda module, args, out: calls.append(args[0].shape[0]))
    model(batch)
    present = int(batch.neighbour_mask.sum())
    assert present > 0
    assert calls == [batch.batch_size + present * frames]


def test_absent_neighbours_do_not_change_the_output(tmp_path):
    cfg = compose_config([*BASE, "fuser=mean"], tmp_path)
    model = build_model(cfg).eval()
    batch = first_batch(cfg)
    batch.neighbour_mask[:, -1] = False
    with torch.no_grad():
        before = model(batch)["fused"]
        batch.history_bev[:, -1] = torch.rand_like(batch.history_bev[:, -1])
        after = model(batch)["fused"]
    torch.testing.assert_close(before, after)


def test_late_fusion_drops_boxes_outside_the_ego_view():
    """Neighbour boxes beyond the ego's grid square or on the ego car are not kept."""
    from latcoop.model.pipelines.late import in_ego_view

    boxes = torch.tensor([[[[10.0, 5.0, 4.5, 2.0, 0.0], [40.0, 0.0, 4.5, 2.0, 0.0], [0.3, -0.2, 4.5, 2.0, 0.1],
                            [-31.0, 31.5, 4.5, 2.0, 0.0], [0.0, -33.0, 4.5, 2.0, 0.0]]]])
    mask = torch.ones(boxes.shape[:-1], dtype=torch.bool)
    kept = in_ego_view(boxes, mask, range_m=32.0)
    assert kept.tolist() == [[[True, False, False, True, False]]]
    assert not in_ego_view(boxes, torch.zeros_like(mask), 32.0).any()


@pytest.mark.parametrize("compensator", ["none", "syncnet"])
def test_the_oracle_fuses_the_supervision_target_instead_of_the_estimate(compensator, tmp_path):
    """model.oracle=true: the fuser receives exactly the neighbours' target features (a perfect
    compensator), not the stale or estimated ones; without it, the stale ones differ from them."""
    overrides = [*BASE, "fuser=disconet", f"compensator={compensator}", "channel=fixed", "channel.tau=2"]
    seen = {}
    for oracle in (False, True):
        torch.manual_seed(0)
        model = build_model(compose_config([*overrides, f"model.oracle={str(oracle).lower()}"], tmp_path)).eval()
        batch = first_batch(compose_config(overrides, tmp_path))
        def keep_first(_module, args, _out, oracle=oracle) -> None:  # the fused call; _targets calls the fuser again
            seen.setdefault(oracle, args[1].clone())

        handle = model.fuser.register_forward_hook(keep_first)
        with torch.no_grad():
            out = model(batch)
            target = model._targets(batch, out)["feature"]
        handle.remove()
        mask = batch.neighbour_mask
        fused_in = seen[oracle][mask]
        if oracle:
            torch.testing.assert_close(fused_in, target)
        else:
            assert not torch.allclose(fused_in, target)


def test_a_fractional_oracle_fuses_that_fraction_of_the_way_to_the_target(tmp_path):
    """model.oracle=0.25: the fuser receives stale + 0.25 (target - stale), computed here from the
    stale map and the target of the same batch; 0 and 1 and non-numbers are refused in one line."""
    overrides = [*BASE, "fuser=disconet", "compensator=none", "channel=fixed", "channel.tau=2"]
    model = build_model(compose_config([*overrides, "model.oracle=0.25"], tmp_path)).eval()
    batch = first_batch(compose_config(overrides, tmp_path))
    seen = []
    handle = model.fuser.register_forward_hook(lambda _m, args, _o: seen.append(args[1].clone()))
    with torch.no_grad():
        out = model(batch)
    handle.remove()
    stale, target = out["stale"], out["targets"]["feature"]
    assert not torch.allclose(stale, target)
    # the last fuser call is the fused map (the target's own fused map is computed before it)
    torch.testing.assert_close(seen[-1][batch.neighbour_mask], 0.75 * stale + 0.25 * target)
    for wrong in ("0", "1.5", "half"):
        with pytest.raises(ConfigError, match="a number between 0 and 1"):
            build_model(compose_config([*overrides, f"model.oracle={wrong}"], tmp_path))


def test_the_flow_oracle_fuses_the_stale_map_moved_by_the_true_motion(tmp_path):
    """model.oracle=flow: the fuser receives the stale map moved along the batch's motion_flow,
    here a uniform shift of one feature cell; data without motion refuses it in one line."""
    from latcoop.geometry.warp import sample_flow

    overrides = [*BASE, "fuser=disconet", "compensator=none", "channel=fixed", "channel.tau=2"]
    model = build_model(compose_config([*overrides, "model.oracle=flow"], tmp_path)).eval()
    batch = first_batch(compose_config(overrides, tmp_path))
    with pytest.raises(ConfigError, match="oracle=flow needs data that knows"):
        model(batch)
    (b, j), grid = batch.neighbour_mask.shape, batch.history_bev.shape[-1]
    batch.motion_flow = torch.zeros(b, j, 3, grid, grid)
    batch.motion_flow[:, :, 2] = 1.0  # known everywhere
    seen = []
    handle = model.fuser.register_forward_hook(lambda _m, args, _o: seen.append(args[1].clone()))
    with torch.no_grad():
        stale = model(batch)["stale"]
        batch.motion_flow[:, :, 0] = 2 * model.range_m / stale.shape[-1]  # content came from one feature cell to the right
        model(batch)
    handle.remove()
    mask = batch.neighbour_mask
    torch.testing.assert_close(seen[0][mask], stale)  # no motion: the stale map itself
    shift = torch.zeros(stale.shape[0], 2, *stale.shape[-2:])
    shift[:, 0] = 1.0
    torch.testing.assert_close(seen[-1][mask], sample_flow(stale, shift))
    torch.testing.assert_close(seen[-1][mask][..., :-1], stale[..., 1:])  # each cell reads its right neighbour


def test_the_erasing_flow_oracle_also_empties_the_cells_a_moved_car_vacated(tmp_path):
    """model.oracle=flow_erase: as flow, and feature cells whose grid cells are mostly unknown (only
    a moved car's old footprint covers them) are zero; the rest is the plain flow oracle's map."""
    overrides = [*BASE, "fuser=disconet", "compensator=none", "channel=fixed", "channel.tau=2"]
    batch = first_batch(compose_config(overrides, tmp_path))
    (b, j), grid = batch.neighbour_mask.shape, batch.history_bev.shape[-1]
    batch.motion_flow = torch.zeros(b, j, 3, grid, grid)
    batch.motion_flow[:, :, 2] = 1.0
    batch.motion_flow[:, :, 2, : grid // 2, : grid // 2] = 0.0  # the top-left quarter was vacated
    seen = {}
    for oracle in ("flow", "flow_erase"):
        torch.manual_seed(0)  # the same weights for both
        model = build_model(compose_config([*overrides, f"model.oracle={oracle}"], tmp_path)).eval()
        handle = model.fuser.register_forward_hook(lambda _m, args, _o, o=oracle: seen.__setitem__(o, args[1].clone()))
        with torch.no_grad():
            model(batch)
        handle.remove()
    mask = batch.neighbour_mask
    plain, erased = seen["flow"][mask], seen["flow_erase"][mask]
    h = plain.shape[-1] // 2
    assert plain[..., :h, :h].abs().sum() > 0 and erased[..., :h, :h].abs().sum() == 0
    torch.testing.assert_close(erased[..., h:, :], plain[..., h:, :])
    torch.testing.assert_close(erased[..., :h, h:], plain[..., :h, h:])


def test_the_grid_oracle_with_no_motion_is_the_stale_map_and_moves_cars_before_encoding(tmp_path):
    """model.oracle=grid_flow: with no car moved the fuser receives exactly the stale map (the grid
    encoded and warped as the message was); a moved block changes it; no motion data: one line."""
    overrides = [*BASE, "fuser=disconet", "compensator=none", "channel=fixed", "channel.tau=2"]
    batch = first_batch(compose_config(overrides, tmp_path))
    torch.manual_seed(0)
    model = build_model(compose_config([*overrides, "model.oracle=grid_flow"], tmp_path)).eval()
    with pytest.raises(ConfigError, match="oracle=grid_flow needs data that knows"):
        model(batch)
    (b, j), grid = batch.neighbour_mask.shape, batch.history_bev.shape[-1]
    batch.motion_flow = torch.zeros(b, j, 3, grid, grid)
    batch.motion_flow[:, :, 2] = 1.0
    seen = []
    handle = model.fuser.register_forward_hook(lambda _m, args, _o: seen.append(args[1].clone()))
    with torch.no_grad():
        stale = model(batch)["stale"]
        batch.motion_flow[:, :, 0, grid // 4 : grid // 2, grid // 4 : grid // 2] = 3.0  # a block came from 3 m away
        model(batch)
    handle.remove()
    mask = batch.neighbour_mask
    torch.testing.assert_close(seen[0][mask], stale)
    assert not torch.allclose(seen[-1][mask], stale)


@pytest.mark.parametrize(("overrides", "wanted"), [
    ([], False), (["model.flow_weight=1.0"], True), (["model.oracle=flow"], True), (["model.oracle=flow_erase"], True), (["model.oracle=grid_flow"], True), (["model.oracle=true"], False),
])
def test_batches_carry_the_world_motion_only_when_something_reads_it(overrides, wanted, tmp_path):
    """motion_flow costs ~5 ms a sample: built only for flow supervision and the flow oracle."""
    datamodule = build_datamodule(compose_config(["data=tiny", *overrides], tmp_path))
    assert datamodule.motion_flow is wanted


@pytest.mark.parametrize(("oracle", "label"), [
    ("false", ""), ("true", "+oracle(current)"), ("flow", "+oracle(flow)"), ("flow_erase", "+oracle(flow_erase)"), ("grid_flow", "+oracle(grid_flow)"), ("0.25", "+oracle(current x0.25)"),
])
def test_reports_name_each_oracle_mode(oracle, label, tmp_path):
    """A fractional oracle's runs are told apart in reports (one row per fraction)."""
    from latcoop.run.tasks import describe

    cfg = compose_config([*BASE, "fuser=disconet", f"model.oracle={oracle}"], tmp_path)
    assert describe(cfg).endswith(f"/anchor{label}")


def test_fase_without_fuse_attention_supervises_its_attention_but_lets_the_fuser_compute_its_own(tmp_path):
    """compensator.fuse_attention=false: the fuser gets no attention (so it computes that of the
    estimated feature, and the detection loss reaches the feature through it), while the estimated
    attention is still trained by the attention loss; true (the paper's form) hands it over."""
    overrides = [*BASE, "fuser=disconet", "compensator=fase", "channel=fixed", "channel.tau=2"]
    for fuse in (True, False):
        torch.manual_seed(0)
        model = build_model(compose_config([*overrides, f"compensator.fuse_attention={str(fuse).lower()}"], tmp_path))
        with torch.no_grad():  # away from the identity start, where W~ equals the attention of F~
            for parameter in model.compensator.parameters():
                parameter.add_(0.1 * torch.randn_like(parameter))
        batch = first_batch(compose_config(overrides, tmp_path))
        handed = []
        handle = model.fuser.register_forward_hook(lambda _m, args, _out, handed=handed: handed.append(args[3]))
        out = model(batch)
        handle.remove()
        losses = model._losses(batch, out)
        assert "attention" in losses and out["estimate"].attention.requires_grad
        if fuse:
            mask = batch.neighbour_mask
            torch.testing.assert_close(handed[0][mask], out["estimate"].attention)
        else:
            assert handed[0] is None
            expected = model.fuser(out["ego"], handed_neighbours(model, batch, out), batch.neighbour_mask)
            torch.testing.assert_close(out["fused"], expected)


def handed_neighbours(model, batch, out) -> torch.Tensor:
    """The neighbours' slots as the pipeline fills them: the estimated feature of each present link."""
    mask = batch.neighbour_mask
    neighbours = out["ego"].new_zeros(*mask.shape, *out["ego"].shape[1:])
    return neighbours.index_put((mask,), out["estimate"].feature)
