"""Bilinear upsampling and average pooling as matrix products equal torch's own operators."""

from __future__ import annotations

import pytest
import torch
import torch.nn.functional as F

from latcoop.core.resample import _pool_matrix, _upsample_matrix, avg_pool, upsample_bilinear


@pytest.mark.parametrize("size, out", [((16, 16), (32, 32)), ((7, 5), (13, 10)), ((4, 4), (16, 16)), ((3, 9), (3, 18)), ((1, 6), (2, 12))])
def test_upsampling_equals_interpolate_in_value_and_gradient(size, out):
    torch.manual_seed(0)
    x = torch.randn(2, 3, *size, dtype=torch.float64, requires_grad=True)
    grad = torch.randn(2, 3, *out, dtype=torch.float64)
    ours = upsample_bilinear(x, out)
    (ours_grad,) = torch.autograd.grad(ours, x, grad)
    theirs = F.interpolate(x, size=out, mode="bilinear", align_corners=False)
    (theirs_grad,) = torch.autograd.grad(theirs, x, grad)
    torch.testing.assert_close(ours, theirs, rtol=0, atol=1e-12)
    torch.testing.assert_close(ours_grad, theirs_grad, rtol=0, atol=1e-12)


@pytest.mark.parametrize("size, kernel", [((32, 32), 2), ((7, 7), 2), ((9, 5), 4), ((16, 16), 4), ((3, 8), 2)])
def test_pooling_equals_avg_pool2d_with_ceil_mode_in_value_and_gradient(size, kernel):
    torch.manual_seed(0)
    x = torch.randn(2, 3, *size, dtype=torch.float64, requires_grad=True)
    ours = avg_pool(x, kernel)
    theirs = F.avg_pool2d(x, kernel, ceil_mode=True)
    assert ours.shape == theirs.shape
    grad = torch.randn_like(theirs)
    torch.testing.assert_close(ours, theirs, rtol=0, atol=1e-12)
    torch.testing.assert_close(torch.autograd.grad(ours, x, grad)[0], torch.autograd.grad(theirs, x, grad)[0], rtol=0, atol=1e-12)


def test_the_one_axis_maps_are_the_textbook_weights():
    """An independent oracle: bilinear x2 weights 0.75 / 0.25 with the edge clamped, pooling 1/k."""
    up = _upsample_matrix(3, 6, torch.float64, torch.device("cpu"))
    expected = torch.tensor([[1, 0, 0], [0.75, 0.25, 0], [0.25, 0.75, 0], [0, 0.75, 0.25], [0, 0.25, 0.75], [0, 0, 1]], dtype=torch.float64)
    torch.testing.assert_close(up, expected)
    pool = _pool_matrix(5, 2, torch.float64, torch.device("cpu"))
    expected = torch.tensor([[0.5, 0.5, 0, 0, 0], [0, 0, 0.5, 0.5, 0], [0, 0, 0, 0, 1]], dtype=torch.float64)
    torch.testing.assert_close(pool, expected)


def test_maps_first_built_in_inference_mode_serve_training_steps():
    """The maps are cached: one built during a test pass (inference mode) must not be an inference
    tensor, which autograd could not save for backward."""
    size = (11, 3)
    with torch.inference_mode():
        upsample_bilinear(torch.randn(1, 1, *size), (22, 6))
        avg_pool(torch.randn(1, 1, 22, 6), 2)
    x = torch.randn(1, 2, *size, requires_grad=True)
    avg_pool(upsample_bilinear(x, (22, 6)), 2).square().sum().backward()  # the maps built above
    assert x.grad is not None and torch.isfinite(x.grad).all()


def test_under_bfloat16_autocast_the_result_is_close_to_interpolate():
    torch.manual_seed(0)
    x = torch.randn(4, 8, 16, 16)
    with torch.autocast("cpu", dtype=torch.bfloat16):
        ours = upsample_bilinear(x.to(torch.bfloat16), (32, 32))
    theirs = F.interpolate(x, size=(32, 32), mode="bilinear", align_corners=False)
    assert ours.dtype == torch.bfloat16
    torch.testing.assert_close(ours.float(), theirs, rtol=0, atol=0.05)


def test_same_size_and_unit_kernel_return_the_input():
    x = torch.randn(1, 2, 5, 5)
    assert upsample_bilinear(x, (5, 5)) is x
    assert avg_pool(x, 1) is x
