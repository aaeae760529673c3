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
