"""Forward splatting: content goes where its own displacement says; vacated cells clear."""

import pytest
import torch

from latcoop.core.errors import DataError
from latcoop.geometry.splat import forward_splat


def test_zero_displacement_is_the_identity():
    maps = torch.randn(2, 3, 5, 7)
    moved, coverage = forward_splat(maps, torch.zeros(2, 2, 5, 7), torch.ones(2, 1, 5, 7))
    assert torch.equal(moved, maps) and torch.equal(coverage, torch.ones(2, 1, 5, 7))


def test_a_whole_cell_shift_equals_slicing_and_clears_what_it_left():
    maps = torch.randn(1, 2, 6, 6)
    displacement = torch.zeros(1, 2, 6, 6)
    displacement[:, 0], displacement[:, 1] = 2.0, -1.0  # two cells right, one up
    moved, coverage = forward_splat(maps, displacement, torch.ones(1, 1, 6, 6))
    assert torch.allclose(moved[..., :5, 2:], maps[..., 1:, :4])
    assert (moved[..., :, :2] == 0).all() and (moved[..., 5, :] == 0).all()  # nothing landed there
    assert coverage.sum() == 5 * 4  # what left the grid is gone


def test_a_fractional_shift_spreads_bilinearly():
    maps = torch.zeros(1, 1, 4, 4)
    maps[0, 0, 1, 1] = 1.0
    displacement = torch.zeros(1, 2, 4, 4)
    displacement[0, :, 1, 1] = torch.tensor([0.25, 0.5])
    weight = torch.ones(1, 1, 4, 4)
    moved, coverage = forward_splat(maps, displacement, weight)
    # cell (1, 1) keeps (1 - 0.25)(1 - 0.5); the others have their own content (0) at weight 1 too
    expected = {(1, 1): 0.375, (1, 2): 0.125, (2, 1): 0.375, (2, 2): 0.125}
    for (r, c), share in expected.items():
        assert coverage[0, 0, r, c] == pytest.approx((1.0 if (r, c) != (1, 1) else 0.0) + share)
        assert moved[0, 0, r, c] == pytest.approx(share / max(1.0, float(coverage[0, 0, r, c])))


def test_a_heavier_moving_cell_outweighs_the_one_it_lands_on():
    maps = torch.zeros(1, 1, 1, 3)
    maps[0, 0, 0, 0], maps[0, 0, 0, 1] = 5.0, 1.0  # a car at column 0, road at column 1
    displacement = torch.zeros(1, 2, 1, 3)
    displacement[0, 0, 0, 0] = 1.0
    weight = torch.tensor([[[[19.0, 1.0, 1.0]]]])
    moved, _ = forward_splat(maps, displacement, weight)
    assert moved[0, 0, 0, 1] == pytest.approx((19 * 5 + 1) / 20)
    assert moved[0, 0, 0, 0] == 0  # vacated


def test_gradients_reach_maps_and_displacement():
    maps = torch.randn(1, 2, 5, 5, requires_grad=True)
    displacement = torch.full((1, 2, 5, 5), 0.3, requires_grad=True)
    moved, _ = forward_splat(maps, displacement, torch.ones(1, 1, 5, 5))
    (moved * torch.randn_like(moved)).sum().backward()
    assert maps.grad.abs().sum() > 0 and displacement.grad.abs().sum() > 0


def test_bad_shapes_are_one_paragraph():
    with pytest.raises(DataError, match="displacement"):
        forward_splat(torch.zeros(1, 2, 4, 4), torch.zeros(1, 1, 4, 4), torch.ones(1, 1, 4, 4))


def test_vectors_turn_with_the_frame():
    """A field of unit x vectors in a source frame turned by 90 degrees points along y in the ego's."""
    import math

    from latcoop.geometry.warp import vectors_to_ego

    field = torch.zeros(1, 2, 8, 8)
    field[:, 0] = 1.0
    turned = vectors_to_ego(field, torch.tensor([[0.0, 0.0, math.pi / 2]]), 16.0)
    inner = turned[0, :, 2:-2, 2:-2]
    assert torch.allclose(inner[0], torch.zeros_like(inner[0]), atol=1e-5)
    assert torch.allclose(inner[1], torch.ones_like(inner[1]), atol=1e-5)
