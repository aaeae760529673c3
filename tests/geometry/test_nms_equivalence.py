"""The trimmed, pair-list NMS gives exactly what the dense D x D formulation gave."""

import math

import pytest
import torch

from latcoop.geometry.iou import rotated_iou, rotated_iou_candidates
from latcoop.geometry.nms import _greedy_keep_pairs, batched_rotated_nms


def _dense_reference(boxes, scores, mask, iou_threshold):
    """The earlier implementation: full padded D x D IoU matrix and a dense fixed-point iteration."""
    b, d = scores.shape
    if d == 0:
        return mask.clone()
    key = torch.where(mask, scores, torch.full_like(scores, -float("inf")))
    order = torch.sort(key, dim=1, descending=True, stable=True).indices
    sorted_boxes = torch.gather(boxes, 1, order.unsqueeze(-1).expand(b, d, 5))
    sorted_valid = torch.gather(mask, 1, order)
    above = torch.ones(d, d, dtype=torch.bool).triu(1)
    pairs = above & sorted_valid.unsqueeze(-1) & sorted_valid.unsqueeze(-2)
    iou = rotated_iou(sorted_boxes, sorted_boxes, pair_mask=pairs, min_iou=iou_threshold)
    suppress = (iou > iou_threshold) & pairs
    keep_sorted = sorted_valid.clone()
    s = suppress.to(torch.float32)
    for _ in range(d + 1):
        hit = torch.bmm(keep_sorted.to(torch.float32).unsqueeze(1), s).squeeze(1) > 0
        new = sorted_valid & ~hit
        if torch.equal(new, keep_sorted):
            break
        keep_sorted = new
    keep = torch.zeros_like(mask)
    keep.scatter_(1, order, keep_sorted)
    return keep


def _clustered(gen, b, d, dtype, cars=12):
    """Detector-like candidates: several jittered boxes per car, cars spread over a 64 m square."""
    car_xy = (torch.rand(b, cars, 2, generator=gen, dtype=dtype) - 0.5) * 60
    car_yaw = (torch.rand(b, cars, generator=gen, dtype=dtype) - 0.5) * 2 * math.pi
    which = torch.randint(0, cars, (b, d), generator=gen)
    xy = torch.gather(car_xy, 1, which[..., None].expand(b, d, 2))
    xy = xy + torch.randn(b, d, 2, generator=gen, dtype=dtype) * 0.6
    yaw = torch.gather(car_yaw, 1, which) + torch.randn(b, d, generator=gen, dtype=dtype) * 0.3
    size = torch.tensor([4.5, 2.0], dtype=dtype) * (1 + 0.15 * torch.randn(b, d, 2, generator=gen, dtype=dtype))
    return torch.cat([xy, size.abs() + 0.1, yaw[..., None]], -1)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("threshold", [0.0, 0.1, 0.15, 0.5])
def test_matches_dense_reference(dtype, threshold):
    gen = torch.Generator().manual_seed(11)
    for trial in range(12):
        b, d = 1 + trial % 5, [0, 1, 7, 40, 130][trial % 5]
        boxes = _clustered(gen, b, d, dtype)
        scores = torch.rand(b, d, generator=gen, dtype=dtype)
        if d > 4:
            scores[:, 1] = scores[:, 3]  # ties resolve by index
            scores[0, 2] = -float("inf")  # a real candidate scoring as low as padding
        # padding anywhere, a full row and (when b > 2) an empty one
        mask = torch.rand(b, d, generator=gen) < [0.2, 0.6, 1.0][trial % 3]
        if b > 2:
            mask[1] = False
            mask[2] = True
        garbage = torch.where(mask[..., None], boxes, torch.full_like(boxes, 1e3))
        ours = batched_rotated_nms(garbage, scores, mask, threshold)
        assert torch.equal(ours, _dense_reference(garbage, scores, mask, threshold)), (trial, b, d)


def test_pair_iou_equals_matrix_entries():
    gen = torch.Generator().manual_seed(12)
    boxes = _clustered(gen, 1, 90, torch.float64)[0]
    full = rotated_iou(boxes, boxes, min_iou=0.2)
    i, j = torch.triu_indices(90, 90, 1)
    pairs = rotated_iou_candidates(boxes, i, j, min_iou=0.2)
    assert torch.equal(pairs, full[i, j])
    assert (pairs > 0).sum() > 20


def test_greedy_keep_over_pairs_solves_a_suppression_chain():
    source, target = torch.tensor([0, 1]), torch.tensor([1, 2])  # a chain 0 -> 1 -> 2
    valid = torch.ones(1, 3, dtype=torch.bool)
    assert _greedy_keep_pairs(source, target, valid).tolist() == [[True, False, True]]
