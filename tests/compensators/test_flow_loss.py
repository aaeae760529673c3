"""Flow supervision: the target at feature resolution, and a loss that is zero only for the true flow."""

import torch

from latcoop.geometry.warp import target_flow
from latcoop.model.flow_loss import flow_agreement, flow_loss


def _motion(E=2, H=16):
    """A 2 x 2-cell car (feature cells of 4 grid cells) whose content came from 3 m to the right, 1 m up;
    the cells it vacated are unknown."""
    motion = torch.zeros(E, 3, H, H)
    motion[:, 2] = 1.0
    motion[:, 0, 4:8, 4:8], motion[:, 1, 4:8, 4:8] = 3.0, 1.0
    motion[:, 2, 4:8, 10:12] = 0.0
    return motion


def test_target_is_in_feature_cells():
    # grid 16 cells over 32 m (2 m each) -> feature 4 x 4 cells of 8 m: 3 m is 0.375 cells
    target, known = target_flow(_motion(), (4, 4), range_m=16.0)
    assert target.shape == (2, 2, 4, 4) and known.shape == (2, 1, 4, 4)
    torch.testing.assert_close(target[0, :, 1, 1], torch.tensor([3.0 / 8, 1.0 / 8]))
    assert (target[:, :, 0, 0] == 0).all() and known[0, 0, 1, 2] == 0.5  # half the cell vacated


def test_loss_is_zero_for_the_true_flow_and_grows_with_the_error():
    motion = _motion()
    target, _ = target_flow(motion, (4, 4), range_m=16.0)
    assert flow_loss(target, motion, 16.0, static_weight=0.5) == 0
    wrong = target.clone()
    wrong[:, 0, 1, 1] += 0.2  # the moving cell off by 0.2 cells
    moved_error = flow_loss(wrong, motion, 16.0, static_weight=0.5)
    torch.testing.assert_close(moved_error, torch.tensor(0.2))
    static_wrong = target.clone()
    static_wrong[:, 1, 3, 3] += 1.0  # one of 14 static cells (16 less the moved and the half-vacated one) off by 1
    torch.testing.assert_close(flow_loss(static_wrong, motion, 16.0, 0.5), torch.tensor(0.5 / 14))
    zero = torch.zeros_like(target)
    assert flow_loss(zero, motion, 16.0, 0.5) > moved_error  # no flow at all is worse


def test_flow_agreement_is_the_share_of_the_motion_a_flow_follows():
    """The true flow follows all of the motion with no error; none follows none of it and errs by
    the motion's size; a flow against the motion follows -1 of it; a sideways flow of the same size
    follows none of it, yet errs."""
    motion = _motion()
    target, _ = target_flow(motion, (4, 4), range_m=16.0)  # one moving cell per link, (0.375, 0.125) cells
    size = 0.375 + 0.125

    def share(flow):
        a = flow_agreement(flow, motion, 16.0)
        return float(a["along"] / a["motion_sq"]), float(a["error_moving_sum"] / a["moving_cells"]), a

    follows, error, a = share(target)
    assert follows == 1 and error == 0 and int(a["moving_cells"]) == 2 and int(a["static_cells"]) == 28
    torch.testing.assert_close(a["motion_moving_sum"] / a["moving_cells"], torch.tensor(size))
    assert share(torch.zeros_like(target))[:2] == (0.0, size)
    assert share(-target)[0] == -1
    sideways = torch.stack([-target[:, 1], target[:, 0]], dim=1)  # the motion turned by 90 degrees
    follows, error, a = share(sideways)
    assert follows == 0 and error > 0 and float(a["flow_moving_sum"] / a["moving_cells"]) == size


def test_the_flow_oracles_move_a_car_and_what_they_leave_behind():
    """A car feature (1 on its cell, 0.5 on the eight around it) that moved one cell to the right:
    ``flow`` copies the car cell and leaves a ghost, ``flow_erase`` empties the old cell but leaves
    the old halo, ``flow_wide`` moves the car with its halo: exactly the stale map shifted."""
    from latcoop.model.flow_loss import moved_by_true_motion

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
    from latcoop.model.flow_loss import grid_moved_by_true_motion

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
    from latcoop.model.flow_loss import flow_in_sender_frame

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
