"""The cost volume: a map shifted by v cells peaks at displacement v; bounds; scale invariance."""

import pytest
import torch

from latcoop.components.compensators.correlation import displacements, local_correlation


@pytest.mark.parametrize("shift", [(0, 0), (1, 0), (-2, 1), (2, -2)])
def test_a_shifted_map_peaks_at_its_displacement(shift):
    dx, dy = shift
    generator = torch.Generator().manual_seed(0)
    before = torch.randn(2, 16, 12, 12, generator=generator)
    after = torch.roll(before, shifts=(dy, dx), dims=(-2, -1))  # content moved by (dx, dy) cells
    volume = local_correlation(after, before, radius=2)
    assert volume.shape == (2, 25, 12, 12)
    inner = volume[..., 2:-2, 2:-2]  # cells whose whole window lies inside the map
    best = inner.argmax(dim=1)
    assert (best == displacements(2).index((dx, dy))).all()
    torch.testing.assert_close(inner.amax(dim=1), torch.ones_like(inner[:, 0]))


def test_outside_the_map_scores_zero_and_scale_does_not_matter():
    generator = torch.Generator().manual_seed(1)
    a, b = torch.randn(1, 4, 5, 5, generator=generator), torch.randn(1, 4, 5, 5, generator=generator)
    volume = local_correlation(a, b, radius=1)
    right = displacements(1).index((1, 0))  # reads b(p - (1, 0)): nothing left of column 0
    assert (volume[0, right, :, 0] == 0).all() and (volume[0, right, :, 1:] != 0).all()
    torch.testing.assert_close(local_correlation(3 * a, 0.5 * b, radius=1), volume)
    assert volume.abs().max() <= 1 + 1e-6
