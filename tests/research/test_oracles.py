"""The research area's oracles (research/oracles): what a perfect compensator would hand the fuser,
evaluated through the ordinary pipeline with its compensation step replaced."""

from __future__ import annotations

import pytest
import torch
from helpers import compose_config
from oracles import Oracle, OraclePipeline, oracle_mode
from oracles.motion import flow_in_sender_frame, grid_moved_by_true_motion, moved_by_true_motion

from latcoop.core.errors import ConfigError
from latcoop.run.build import build_datamodule, build_model

BASE = ["data=random", "data.grid.cell=2.0", "data.batch_size=3"]


def first_batch(cfg):
    return next(iter(build_datamodule(cfg).train_dataloader()))


def oracle_model(cfg, mode):
    """The detector of ``cfg`` (eval mode) with its pipeline replaced by the oracle's, as the callback does."""
    model = build_model(cfg).eval()
    Oracle(mode).on_test_start(None, model)
    assert isinstance(model.pipeline, OraclePipeline)
    return model


@pytest.mark.parametrize("compensator", ["none", "syncnet"])
def test_the_oracle_fuses_the_supervision_target_instead_of_the_estimate(compensator, tmp_path):
    """The target oracle: the fuser receives exactly the neighbours' target features (a perfect
    compensator), not the stale or estimated ones; without it, the stale ones differ from them."""
    overrides = [*BASE, "fuser=disconet", f"compensator={compensator}", "channel=fixed", "channel.tau=2"]
    seen = {}
    for oracle in (False, True):
        torch.manual_seed(0)
        cfg = compose_config(overrides, tmp_path)
        model = oracle_model(cfg, "target") if oracle else build_model(cfg).eval()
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
    """The oracle 0.25: the fuser receives stale + 0.25 (target - stale), computed here from the
    stale map and the target of the same batch; 0 and 1 and non-numbers are refused in one line."""
    overrides = [*BASE, "fuser=disconet", "compensator=none", "channel=fixed", "channel.tau=2"]
    model = oracle_model(compose_config(overrides, tmp_path), 0.25)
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
            oracle_mode(float(wrong) if wrong[0].isdigit() else wrong)


def test_the_flow_oracle_fuses_the_stale_map_moved_by_the_true_motion(tmp_path):
    """The flow oracle: the fuser receives the stale map moved along the batch's motion_flow,
    here a uniform shift of one feature cell; data without motion refuses it in one line."""
    from latcoop.geometry.warp import sample_flow

    overrides = [*BASE, "fuser=disconet", "compensator=none", "channel=fixed", "channel.tau=2"]
    model = oracle_model(compose_config(overrides, tmp_path), "flow")
    batch = first_batch(compose_config(overrides, tmp_path))
    with pytest.raises(ConfigError, match="oracle flow needs data that knows"):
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
    """flow_erase: as flow, and feature cells whose grid cells are mostly unknown (only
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
        model = oracle_model(compose_config(overrides, tmp_path), oracle)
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
    """grid_flow: with no car moved the fuser receives exactly the stale map (the grid
    encoded and warped as the message was); a moved block changes it; no motion data: one line."""
    overrides = [*BASE, "fuser=disconet", "compensator=none", "channel=fixed", "channel.tau=2"]
    batch = first_batch(compose_config(overrides, tmp_path))
    torch.manual_seed(0)
    model = oracle_model(compose_config(overrides, tmp_path), "grid_flow")
    with pytest.raises(ConfigError, match="oracle grid_flow needs data that knows"):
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


def test_the_flow_oracles_move_a_car_and_what_they_leave_behind():
    """A car feature (1 on its cell, 0.5 on the eight around it) that moved one cell to the right:
    ``flow`` copies the car cell and leaves a ghost, ``flow_erase`` empties the old cell but leaves
    the old halo, ``flow_wide`` moves the car with its halo: exactly the stale map shifted."""

    stale = torch.zeros(1, 1, 8, 8)
    stale[..., 2:5, 2:5] = 0.5
    stale[..., 3, 3] = 1.0
    motion = torch.zeros(1, 3, 8, 8)  # grid = feature cells of 1 m (range 4 m)
    motion[:, 2] = 1.0
    motion[:, 0, 3, 4] = -1.0  # the content of cell (3, 4) was one cell to the left
    motion[:, 2, 3, 3] = 0.0  # the old footprint: vacated
    flow = moved_by_true_motion(stale, motion, 4.0, "flow")
    assert flow[0, 0, 3, 4] == 1.0 and flow[0, 0, 3, 3] == 1.0  # the car and its ghost
    erased = moved_by_true_motion(stale, motion, 4.0, "flow_erase")
    assert erased[0, 0, 3, 4] == 1.0 and erased[0, 0, 3, 3] == 0.0 and erased[0, 0, 3, 2] == 0.5
    wide = moved_by_true_motion(stale, motion, 4.0, "flow_wide")
    torch.testing.assert_close(wide, torch.roll(stale, 1, dims=-1))


def test_the_grid_oracle_moves_occupied_cells_and_empties_what_they_left():
    """grid_flow's grid: a car's occupied cells read from where they were (2 m to the left, two grid
    cells of 1 m); the cells of its old footprint that the new one does not cover are empty."""

    grid = torch.zeros(1, 2, 8, 8)
    grid[:, :, 3:5, 2:4] = 1.0  # the car at t - tau: rows 3-4, columns 2-3
    grid[:, 0, 7, 7] = 1.0  # a static return elsewhere
    motion = torch.zeros(1, 3, 8, 8)
    motion[:, 2] = 1.0
    motion[:, 0, 3:5, 4:6] = -2.0  # at t the car covers columns 4-5; its content came from 2 m left
    motion[:, 2, 3:5, 2:4] = 0.0  # the old footprint, vacated
    moved = grid_moved_by_true_motion(grid, motion, range_m=4.0)
    expected = torch.zeros_like(grid)
    expected[:, :, 3:5, 4:6] = 1.0
    expected[:, 0, 7, 7] = 1.0
    torch.testing.assert_close(moved, expected)


def test_the_motion_seen_from_a_sender_moves_with_its_frame():
    """flow_in_sender_frame: a sender 2 m to the ego's right (1 m cells) sees the ego's cell (3, 5)
    at its own (3, 3); turned by 90 degrees, the ego's +x motion is the sender's -y. Outside the ego's
    grid everything is static and known."""

    motion = torch.zeros(1, 3, 8, 8)
    motion[:, 2] = 1.0
    motion[:, 0, 3, 5] = 1.5
    motion[:, 2, 3, 6] = 0.0  # a vacated cell
    shifted = flow_in_sender_frame(motion, torch.tensor([[2.0, 0.0, 0.0]]), range_m=4.0)
    assert shifted[0, 0, 3, 3] == 1.5 and shifted[0, 0].abs().sum() == 1.5
    assert shifted[0, 2, 3, 4] == 0 and shifted[0, 2, :, 6:].eq(1).all()  # beyond the ego's grid: known
    turned = flow_in_sender_frame(motion, torch.tensor([[0.0, 0.0, torch.pi / 2]]), range_m=4.0)
    at = turned[0, :2].abs().sum(0).nonzero()
    assert len(at) == 1
    torch.testing.assert_close(turned[0, :2, at[0, 0], at[0, 1]], torch.tensor([0.0, -1.5]), atol=1e-5, rtol=0)


def test_the_oracle_is_for_evaluation_of_intermediate_fusion_only(tmp_path):
    """The callback refuses a fit and a late-fusion detector in one line each."""
    model = build_model(compose_config([*BASE, "fuser=disconet"], tmp_path))
    with pytest.raises(ConfigError, match="evaluation only"):
        Oracle("flow").on_fit_start(None, model)
    late = build_model(compose_config([*BASE, "fuser=late"], tmp_path))
    with pytest.raises(ConfigError, match="'output' stage"):
        Oracle("target").on_validation_start(None, late)
