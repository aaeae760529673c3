"""Rotated boxes, IoU and NMS against shapely polygons and a greedy reference loop."""

import math

import numpy as np
import pytest
import shapely
import torch
from helpers import box_polygon

from latcoop.core.errors import DataError
from latcoop.geometry import boxes as B
from latcoop.geometry import se2
from latcoop.geometry.iou import rotated_iou, rotated_iou_pairs
from latcoop.geometry.nms import batched_rotated_nms, rotated_nms


def _shapely_iou(a, b):
    pa = np.array([box_polygon(r) for r in a.tolist()])
    pb = np.array([box_polygon(r) for r in b.tolist()])
    inter = shapely.area(shapely.intersection(pa, pb))
    union = shapely.area(pa) + shapely.area(pb) - inter
    return inter / union


def _random_boxes(n, gen, spread=4.0):
    xy = (torch.rand(n, 2, generator=gen, dtype=torch.float64) - 0.5) * 2 * spread
    size = 0.5 + torch.rand(n, 2, generator=gen, dtype=torch.float64) * 5
    yaw = (torch.rand(n, 1, generator=gen, dtype=torch.float64) - 0.5) * 4 * math.pi
    return torch.cat([xy, size, yaw], 1)


def test_corners_match_shapely_and_are_counter_clockwise():
    gen = torch.Generator().manual_seed(1)
    boxes = _random_boxes(50, gen)
    pts = B.corners(boxes)
    for box, quad in zip(boxes, pts, strict=True):
        poly = shapely.Polygon(quad.tolist())
        ref = box_polygon(box)
        assert poly.is_valid and poly.exterior.is_ccw
        assert abs(poly.symmetric_difference(ref).area) < 1e-9
        assert abs(poly.area - float(box[2] * box[3])) < 1e-9


def test_encode_decode_round_trip():
    gen = torch.Generator().manual_seed(2)
    boxes = _random_boxes(200, gen)
    anchors = _random_boxes(200, gen)
    codes = B.encode(boxes, anchors)
    back = B.decode(codes, anchors)
    torch.testing.assert_close(back[:, :4], boxes[:, :4])
    dyaw = se2.wrap_angle(back[:, 4] - boxes[:, 4])
    assert dyaw.abs().max() < 1e-9
    # targets are relative to the anchor diagonal and zero for the anchor itself
    zero = B.encode(anchors, anchors)
    torch.testing.assert_close(zero, torch.tensor([0, 0, 0, 0, 0, 1.0], dtype=torch.float64).expand(200, 6))
    diag = torch.sqrt(anchors[:, 2] ** 2 + anchors[:, 3] ** 2)
    torch.testing.assert_close(codes[:, 0] * diag, boxes[:, 0] - anchors[:, 0])


def test_transform_matches_polygon_transform():
    gen = torch.Generator().manual_seed(3)
    boxes = _random_boxes(20, gen)
    pose = torch.tensor([1.5, -2.0, 0.7], dtype=torch.float64)
    moved = B.transform(boxes, pose)
    for box, new in zip(boxes, moved, strict=True):
        ref = shapely.affinity.rotate(box_polygon(box), 0.7, origin=(0, 0), use_radians=True)
        ref = shapely.affinity.translate(ref, 1.5, -2.0)
        assert ref.symmetric_difference(box_polygon(new)).area < 1e-9


def _special_pairs():
    a, b = [], []
    base = [(0, 0, 4, 2, 0.3), (1, -2, 3, 3, 0.0), (5, 5, 4.5, 1.8, -2.0)]
    for box in base:
        x, y, length, width, yaw = box
        a.append(box), b.append(box)  # identical
        a.append(box), b.append((x, y, length, width, yaw + math.pi))  # identical, flipped heading
        a.append(box), b.append((x, y, length, width, yaw + math.pi / 2))  # rotated by 90 degrees
        a.append(box), b.append((x, y, length * 0.5, width * 0.5, yaw))  # nested, same heading
        a.append(box), b.append((x, y, width * 0.4, width * 0.4, yaw + 0.7))  # nested, rotated
        a.append(box), b.append((x + 50, y, length, width, yaw))  # disjoint far
        c, s = math.cos(yaw), math.sin(yaw)
        a.append(box), b.append((x + c * length, y + s * length, length, width, yaw))  # touching edge
        a.append(box), b.append((x + c * length * 0.5, y + s * length * 0.5, length, width, yaw))  # half
        # touching at a corner only
        a.append(box), b.append((x + c * length - s * width, y + s * length + c * width, length, width, yaw))
    a.append((0, 0, 2, 2, 0)), b.append((0, 0, 2, 2, math.pi / 4))  # octagon intersection
    a.append((0, 0, 2, 2, 0)), b.append((2, 0, 2, 2, 0))  # axis-aligned touching
    return torch.tensor(a, dtype=torch.float64), torch.tensor(b, dtype=torch.float64)


def test_rotated_iou_matches_shapely_on_thousands_of_pairs():
    gen = torch.Generator().manual_seed(4)
    a = _random_boxes(3000, gen, spread=3.0)
    b = _random_boxes(3000, gen, spread=3.0)
    sa, sb = _special_pairs()
    a, b = torch.cat([a, sa]), torch.cat([b, sb])
    ours = rotated_iou_pairs(a, b).numpy()
    ref = _shapely_iou(a, b)
    assert np.abs(ours - ref).max() < 1e-5
    assert (ref > 0).sum() > 1000  # the random set really exercises overlaps
    # the special cases hit the values they are built to hit
    n = len(sa)
    special = ours[-n:]
    assert np.allclose(special[[0, 1, 9, 10, 18, 19]], 1.0, atol=1e-9)
    assert np.allclose(special[[5, 6, 8]], 0.0, atol=1e-9)
    assert abs(special[3] - 0.25) < 1e-9 and abs(special[7] - 1 / 3) < 1e-9


def test_rotated_iou_matrix_and_float32():
    gen = torch.Generator().manual_seed(5)
    a = _random_boxes(40, gen).float()
    b = _random_boxes(30, gen).float()
    mat = rotated_iou(a, b)
    assert mat.shape == (40, 30) and mat.dtype == torch.float32
    ref = _shapely_iou(a.repeat_interleave(30, 0).double(), b.repeat(40, 1).double()).reshape(40, 30)
    assert np.abs(mat.numpy() - ref).max() < 1e-5
    batched = rotated_iou(torch.stack([a, a.flip(0)]), torch.stack([b, b]))
    torch.testing.assert_close(batched[0], mat)
    torch.testing.assert_close(batched[1], mat.flip(0))
    assert rotated_iou(a[:0], b).shape == (0, 30)
    with pytest.raises(DataError, match=r"\(40, 4\)"):
        rotated_iou(a[:, :4], b)


def _reference_nms(boxes, scores, thr):
    order = sorted(range(len(scores)), key=lambda i: (-float(scores[i]), i))
    polys = [box_polygon(b) for b in boxes.tolist()]
    kept = []
    for i in order:
        ok = True
        for j in kept:
            inter = polys[i].intersection(polys[j]).area
            if inter / (polys[i].area + polys[j].area - inter) > thr:
                ok = False
                break
        if ok:
            kept.append(i)
    return kept


@pytest.mark.parametrize("thr", [0.1, 0.3, 0.5])
def test_rotated_nms_matches_greedy_reference(thr):
    gen = torch.Generator().manual_seed(6)
    for _ in range(5):
        boxes = _random_boxes(60, gen, spread=6.0)
        scores = torch.rand(60, generator=gen, dtype=torch.float64)
        scores[5] = scores[7]  # a tie resolves by index, as in the reference
        kept = rotated_nms(boxes, scores, thr).tolist()
        assert kept == _reference_nms(boxes, scores, thr)


def test_batched_nms_matches_per_frame_and_ignores_padding():
    gen = torch.Generator().manual_seed(7)
    boxes = _random_boxes(3 * 40, gen, spread=5.0).reshape(3, 40, 5)
    scores = torch.rand(3, 40, generator=gen, dtype=torch.float64)
    mask = torch.rand(3, 40, generator=gen) > 0.3
    mask[2] = False  # a frame with no candidates at all
    keep = batched_rotated_nms(boxes, scores, mask, 0.2)
    assert not keep[~mask].any()
    for i in range(3):
        idx = mask[i].nonzero().squeeze(1)
        ref = sorted(idx[_reference_nms(boxes[i, idx], scores[i, idx], 0.2)].tolist())
        assert keep[i].nonzero().squeeze(1).tolist() == ref


def test_min_iou_prefilter_and_pair_mask_only_drop_what_they_promise():
    gen = torch.Generator().manual_seed(8)
    a, b = _random_boxes(120, gen, spread=3.0), _random_boxes(90, gen, spread=3.0)
    full = rotated_iou(a, b)
    fast = rotated_iou(a, b, min_iou=0.3)
    high = full >= 0.3
    assert high.sum() > 20
    torch.testing.assert_close(fast[high], full[high])
    assert ((fast[~high] == 0) | (fast[~high] == full[~high])).all()
    pair_mask = torch.rand(120, 90, generator=gen) > 0.5
    masked = rotated_iou(a, b, pair_mask=pair_mask)
    torch.testing.assert_close(masked, torch.where(pair_mask, full, torch.zeros_like(full)))
