"""SE(2) algebra against homogeneous matrices, and BEV warping against analytic cell positions."""

import math

import numpy as np
import pytest
import torch

from latcoop.core.errors import DataError
from latcoop.geometry import se2
from latcoop.geometry.warp import warp_to_ego


def _mat(p):
    c, s = math.cos(p[2]), math.sin(p[2])
    return np.array([[c, -s, p[0]], [s, c, p[1]], [0, 0, 1.0]])


def test_se2_against_numpy_matrices():
    g = torch.Generator().manual_seed(0)
    a = torch.randn(20, 3, generator=g, dtype=torch.float64) * 3
    b = torch.randn(20, 3, generator=g, dtype=torch.float64) * 3
    pts = torch.randn(20, 7, 2, generator=g, dtype=torch.float64)
    ab = se2.compose(a, b)
    inv = se2.inverse(a)
    rel = se2.relative(a, b)
    mapped = se2.apply(a, pts)
    for i in range(20):
        ma, mb = _mat(a[i].tolist()), _mat(b[i].tolist())
        np.testing.assert_allclose(se2.to_matrix(ab[i]).numpy(), ma @ mb, atol=1e-9)
        np.testing.assert_allclose(se2.to_matrix(inv[i]).numpy(), np.linalg.inv(ma), atol=1e-9)
        np.testing.assert_allclose(se2.to_matrix(rel[i]).numpy(), np.linalg.inv(mb) @ ma, atol=1e-9)
        homo = np.concatenate([pts[i].numpy(), np.ones((7, 1))], 1)
        np.testing.assert_allclose(mapped[i].numpy(), (ma @ homo.T).T[:, :2], atol=1e-9)
    np.testing.assert_allclose(se2.from_matrix(se2.to_matrix(a)).numpy()[:, :2], a[:, :2].numpy())


def _centre(index: int, range_m: float, cell: float) -> float:
    return -range_m + (index + 0.5) * cell


@pytest.mark.parametrize("mode", ["bilinear", "nearest"])
def test_warp_single_cell_lands_at_transformed_location(mode):
    range_m, size = 8.0, 16
    cell = 2 * range_m / size
    # poses that map cell centres onto cell centres: 90-degree multiples and whole-cell shifts
    poses = [
        (0.0, 0.0, 0.0),
        (2 * cell, -3 * cell, 0.0),
        (0.0, 0.0, math.pi / 2),
        (0.0, 0.0, -math.pi / 2),
        (0.0, 0.0, math.pi),
        (cell, 2 * cell, math.pi / 2),
        (-4 * cell, cell, -math.pi / 2),
    ]
    src_rc = [(3, 9), (10, 5), (4, 12), (7, 7), (2, 3), (9, 11), (12, 6)]
    n = len(poses)
    maps = torch.zeros(n, 2, size, size)
    for i, (r, c) in enumerate(src_rc):
        maps[i, :, r, c] = torch.tensor([1.0, 5.0])
    pose = torch.tensor(poses)
    out = warp_to_ego(maps, pose, range_m, mode=mode)
    assert out.shape == maps.shape
    for i, ((r, c), p) in enumerate(zip(src_rc, poses, strict=True)):
        x_s, y_s = _centre(c, range_m, cell), _centre(r, range_m, cell)
        x_t = math.cos(p[2]) * x_s - math.sin(p[2]) * y_s + p[0]
        y_t = math.sin(p[2]) * x_s + math.cos(p[2]) * y_s + p[1]
        col, row = round((x_t + range_m) / cell - 0.5), round((y_t + range_m) / cell - 0.5)
        expected = torch.zeros(2, size, size)
        expected[:, row, col] = torch.tensor([1.0, 5.0])
        torch.testing.assert_close(out[i], expected, atol=1e-4, rtol=0)


def test_warp_generic_pose_moves_blob_centroid():
    range_m, size = 16.0, 64
    cell = 2 * range_m / size
    coords = (torch.arange(size) + 0.5) * cell - range_m
    yy, xx = torch.meshgrid(coords, coords, indexing="ij")
    src = torch.tensor([3.0, -2.0])
    blob = torch.exp(-((xx - src[0]) ** 2 + (yy - src[1]) ** 2) / (2 * 1.5**2))
    pose = torch.tensor([[1.7, 2.3, 0.6]])
    out = warp_to_ego(blob[None, None], pose, range_m)[0, 0]
    expected = se2.apply(pose[0], src)
    centroid = torch.stack([(out * xx).sum() / out.sum(), (out * yy).sum() / out.sum()])
    torch.testing.assert_close(centroid, expected, atol=0.05, rtol=0)


def test_warp_outside_is_zero_and_bad_shapes_fail():
    maps = torch.ones(1, 1, 8, 8)
    out = warp_to_ego(maps, torch.tensor([[100.0, 0.0, 0.0]]), 4.0)
    assert out.abs().max() == 0
    with pytest.raises(DataError, match=r"\[2, 3\]"):
        warp_to_ego(torch.ones(2, 1, 8, 8), torch.zeros(3, 3), 4.0)
