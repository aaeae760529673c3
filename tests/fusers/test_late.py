"""late: merging detections with rotated NMS, against a shapely greedy-NMS oracle."""

from __future__ import annotations

import math

import pytest
import torch
from shapely.geometry import Polygon

from latcoop.errors import ConfigError
from latcoop.types import Detections


def polygon(box) -> Polygon:
    x, y, length, width, yaw = [float(v) for v in box]
    c, s = math.cos(yaw), math.sin(yaw)
    pts = [(dx * length / 2, dy * width / 2) for dx, dy in ((1, 1), (-1, 1), (-1, -1), (1, -1))]
    return Polygon([(x + c * px - s * py, y + s * px + c * py) for px, py in pts])


def greedy_nms(boxes, scores, threshold):
    """Plain greedy NMS with shapely IoU: indices kept, by descending score."""
    order = sorted(range(len(scores)), key=lambda i: -float(scores[i]))
    kept = []
    for i in order:
        p = polygon(boxes[i])
        if all(
            p.intersection(polygon(boxes[k])).area / p.union(polygon(boxes[k])).area <= threshold
            for k in kept
        ):
            kept.append(i)
    return kept


def random_boxes(gen, *shape):
    centre = torch.rand(*shape, 2, generator=gen) * 8 - 4  # crowded: plenty of overlaps
    size = torch.rand(*shape, 2, generator=gen) * 2 + torch.tensor([3.0, 1.5])
    yaw = torch.rand(*shape, 1, generator=gen) * 2 * math.pi - math.pi
    return torch.cat([centre, size, yaw], dim=-1)


def test_matches_greedy_shapely_reference(build_fuser):
    fuser = build_fuser("late", iou_threshold=0.2, max_detections=0)
    assert fuser.stage == "output"
    gen = torch.Generator().manual_seed(0)
    b, d0, j, d = 3, 5, 2, 4
    ego = Detections(
        random_boxes(gen, b, d0), torch.rand(b, d0, generator=gen), torch.rand(b, d0, generator=gen) > 0.3
    )
    boxes = random_boxes(gen, b, j, d)
    scores = torch.rand(b, j, d, generator=gen)
    mask = torch.rand(b, j, d, generator=gen) > 0.3
    boxes_garbage = torch.where(mask[..., None], boxes, torch.full_like(boxes, float("nan")))
    out = fuser(ego, boxes_garbage, scores, mask)
    for i in range(b):
        cand_boxes = [ego.boxes[i, k] for k in range(d0) if ego.mask[i, k]]
        cand_scores = [ego.scores[i, k] for k in range(d0) if ego.mask[i, k]]
        cand_boxes += [boxes[i, a, k] for a in range(j) for k in range(d) if mask[i, a, k]]
        cand_scores += [scores[i, a, k] for a in range(j) for k in range(d) if mask[i, a, k]]
        kept = greedy_nms(cand_boxes, cand_scores, 0.2)
        n = int(out.mask[i].sum())
        assert n == len(kept)
        assert torch.all(out.mask[i, :n]) and not torch.any(out.mask[i, n:])
        torch.testing.assert_close(out.boxes[i, :n], torch.stack([cand_boxes[k] for k in kept]))
        torch.testing.assert_close(out.scores[i, :n], torch.stack([cand_scores[k] for k in kept]))


def test_duplicate_of_the_same_car_is_merged(build_fuser):
    fuser = build_fuser("late")
    car = torch.tensor([[10.0, 2.0, 4.0, 2.0, 0.3]])
    ego = Detections(car[None], torch.tensor([[0.8]]), torch.tensor([[True]]))
    seen = torch.stack(
        [car + torch.tensor([0.2, 0.0, 0.0, 0.0, 0.0]), torch.tensor([[-10.0, 0, 4, 2, 0]])], dim=1
    )
    out = fuser(ego, seen[None], torch.tensor([[[0.9, 0.7]]]), torch.tensor([[[True, True]]]))
    assert out.mask.sum() == 2
    torch.testing.assert_close(out.scores[0], torch.tensor([0.9, 0.7]))


def test_cap_and_errors(build_fuser):
    fuser = build_fuser("late", max_detections=2)
    gen = torch.Generator().manual_seed(1)
    far = torch.arange(6.0)[:, None] * torch.tensor([20.0, 0, 0, 0, 0]) + torch.tensor([0.0, 0, 4, 2, 0])
    ego = Detections(far[None], torch.rand(1, 6, generator=gen), torch.ones(1, 6, dtype=torch.bool))
    out = fuser(ego, torch.zeros(1, 1, 0, 5), torch.zeros(1, 1, 0), torch.zeros(1, 1, 0, dtype=torch.bool))
    assert out.boxes.shape == (1, 2, 5) and out.mask.all()
    assert torch.equal(out.scores[0], ego.scores[0].sort(descending=True).values[:2])
    with pytest.raises(ConfigError, match=r"\[1, 1, 3, 4\]"):
        fuser(ego, torch.zeros(1, 1, 3, 4), torch.zeros(1, 1, 3), torch.zeros(1, 1, 3, dtype=torch.bool))
    with pytest.raises(ConfigError, match="iou_threshold"):
        build_fuser_args = {"iou_threshold": 1.5}
        from latcoop.components.fusers.late import LateFuser

        LateFuser(**build_fuser_args)
