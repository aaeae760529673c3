"""late: merging detections with rotated NMS, against a shapely greedy-NMS oracle."""

from __future__ import annotations

import math

import pytest
import torch
from helpers import box_polygon

from latcoop.core.errors import ConfigError
from latcoop.core.records import Detections


def greedy_nms(boxes, scores, threshold):
    """Plain greedy NMS with shapely IoU: indices kept, by descending score."""
    order = sorted(range(len(scores)), key=lambda i: -float(scores[i]))
    kept = []
    for i in order:
        p = box_polygon(boxes[i])
        if all(
            p.intersection(box_polygon(boxes[k])).area / p.union(box_polygon(boxes[k])).area <= threshold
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


# -- detecting each received frame once -------------------------------------------------------------


def test_distinct_frames_groups_equal_grids_exactly(monkeypatch):
    import latcoop.components.fusers.late as late

    gen = torch.Generator().manual_seed(2)
    pool = (torch.rand(5, 2, 6, 7, generator=gen) > 0.7).float()
    pick = torch.tensor([3, 1, 3, 0, 1, 1, 4, 3, 2])
    frames = pool[pick]
    distinct, inverse = late.distinct_frames(frames)
    assert distinct.tolist() == [0, 1, 3, 6, 8]  # first occurrences, in order
    assert torch.equal(frames[distinct[inverse]], frames)
    # a subset of rows of a strided view; integer grids
    view = pool[pick].to(torch.uint8).transpose(0, 1)[0]  # [9, 6, 7], not contiguous
    rows = torch.tensor([8, 0, 2, 7, 5])
    distinct, inverse = late.distinct_frames(view, rows)
    assert distinct.tolist() == [8, 0, 5] and torch.equal(view[distinct[inverse]], view[rows])
    # equal fingerprints of different grids (forced here) never merge them: one row per frame
    key = (frames[0].numel(), torch.float32, "cpu")
    monkeypatch.setitem(late._FINGERPRINT_WEIGHTS, key, torch.zeros(frames[0].numel()))
    distinct, inverse = late.distinct_frames(frames)
    assert distinct.tolist() == list(range(9)) and inverse.tolist() == list(range(9))
    assert late.distinct_frames(frames[:1])[0].tolist() == [0]


def _tiny_detector(compensator: str):
    from pathlib import Path

    from omegaconf import OmegaConf

    from latcoop.core import registry
    from latcoop.model.detector import CollaborativeDetector

    conf = Path(__file__).resolve().parents[2] / "conf"
    cfg = OmegaConf.create(
        {
            "data": {"grid": {"z_cells": 2, "range": 8.0, "cell": 0.5}, "history": 3},
            "encoder": OmegaConf.load(conf / "encoder" / "bev_unet.yaml"),
            "compensator": OmegaConf.load(conf / "compensator" / f"{compensator}.yaml"),
            "fuser": OmegaConf.load(conf / "fuser" / "late.yaml"),
            "head": OmegaConf.load(conf / "head" / "anchor.yaml"),
        }
    )
    cfg.head.score_threshold = 0.56
    parts = {g: registry.build(g, OmegaConf.to_container(cfg[g], resolve=True)) for g in ("encoder", "compensator", "fuser", "head")}
    torch.manual_seed(0)
    model = CollaborativeDetector(**parts, range_m=8.0).eval()
    with torch.no_grad():  # no background prior and spread scores: NMS gets clusters and isolated boxes
        model.head.cls.bias.zero_()
        model.head.cls.weight.normal_(0.0, 50.0)
    return model


def _shared_batch(b=4, j=3, k=3, seed=0):
    """Egos receiving copies of the same few grids (as neighbours of one time step do)."""
    from latcoop.core.records import CollabBatch

    gen = torch.Generator().manual_seed(seed)
    pool = (torch.rand(6, 2, 32, 32, generator=gen) > 0.8).float()
    history = pool[torch.randint(0, 6, (b, j, k), generator=gen)]
    pose = torch.cat([torch.rand(b, j, k, 2, generator=gen) * 6 - 3, torch.rand(b, j, k, 1, generator=gen) * 6 - 3], -1)
    mask = torch.rand(b, j, generator=gen) > 0.3
    mask[0] = True
    mask[1] = False
    zeros = torch.zeros(b, j, 2, 32, 32)
    return CollabBatch(
        ego_bev=pool[torch.randint(0, 6, (b,), generator=gen)],
        history_bev=history,
        history_pose=pose,
        tau=torch.where(mask, torch.full((b, j), 2), torch.zeros(b, j, dtype=torch.long)),
        neighbour_mask=mask,
        current_bev=zeros,
        current_pose=torch.zeros(b, j, 3),
        gt_boxes=torch.zeros(b, 0, 5),
        gt_mask=torch.zeros(b, 0, dtype=torch.bool),
    )


def _reference_late_detections(model, batch):
    """The per-link formulation: every received frame detected and decoded on its own pass."""
    from latcoop.geometry.boxes import transform_boxes
    from latcoop.latency.frames import FRAME_S
    from latcoop.model.pipelines.late import in_ego_view, pad_dim

    mask = batch.neighbour_mask
    b, j = mask.shape
    ego = model.head.decode(model(batch)["raw"])
    level = model.compensator.level
    k = batch.history if level == "detection" else 1
    frames = batch.history_bev[:, :, -k:][mask]
    e = frames.shape[0]
    encoded = model.encoder(frames.flatten(0, 1))
    own = model.head.decode(model.head(encoded.feature, encoded.skips))
    poses = batch.history_pose[:, :, -k:][mask].flatten(0, 1)
    dn = own.boxes.shape[1]
    in_ego = transform_boxes(own.boxes, poses[:, None, :].expand(-1, dn, -1)).view(e, k, dn, 5)
    s, m = own.scores.view(e, k, dn), own.mask.view(e, k, dn)
    if level == "detection":
        in_ego, s, m = model.compensator(in_ego, s, m, batch.tau[mask], FRAME_S)
    else:
        in_ego, s, m = in_ego[:, -1], s[:, -1], m[:, -1]
    d = max(ego.boxes.shape[1], in_ego.shape[1])
    boxes = torch.zeros(b, j, d, 5).index_put((mask,), pad_dim(in_ego, 1, d))
    scores = torch.zeros(b, j, d).index_put((mask,), pad_dim(s, 1, d))
    present = torch.zeros(b, j, d, dtype=torch.bool).index_put((mask,), pad_dim(m, 1, d))
    return model.fuser(ego, boxes, scores, in_ego_view(boxes, present, model.range_m))


@pytest.mark.parametrize("compensator", ["none", "kalman"])
def test_late_detections_match_the_per_link_formulation(compensator):
    model = _tiny_detector(compensator)
    batch = _shared_batch()
    with torch.no_grad():
        ours = model.detect(batch)
        ref = _reference_late_detections(model, batch)
    assert ours.mask.sum() > 10  # the merge really has work to do
    assert torch.equal(ours.mask, ref.mask)
    # the head's convolutions may round differently for another batch size (last float32 bits)
    torch.testing.assert_close(ours.boxes, ref.boxes, atol=1e-4, rtol=0)
    torch.testing.assert_close(ours.scores, ref.scores, atol=1e-5, rtol=0)


def test_head_decode_matches_the_untrimmed_formulation():
    """decode trims the top-k to the real candidates before NMS; the result is what the full width gave."""
    import torch.nn.functional as F

    from latcoop.geometry import boxes as box_ops
    from latcoop.geometry.nms import batched_rotated_nms

    model = _tiny_detector("none")
    head = model.head
    with torch.no_grad():
        raw = model(_shared_batch(b=6, seed=3))["raw"]
        ours = head.decode(raw)
        logits, codes, anchors = head._flatten(raw)
        scores = F.softmax(logits, -1)[..., 1]
        b, k = scores.shape
        top_scores, top_idx = scores.topk(min(head.pre_nms_top_k, k), dim=1)
        top_boxes = box_ops.decode(torch.gather(codes, 1, top_idx[..., None].expand(-1, -1, 6)), anchors[top_idx])
        keep = batched_rotated_nms(top_boxes, top_scores, top_scores >= head.score_threshold, head.nms_iou)
        d = min(head.max_detections, int(keep.sum(1).max()))
        best_scores, best = torch.where(keep, top_scores, torch.full_like(top_scores, -1.0)).topk(d, dim=1)
        mask = best_scores >= 0
    assert 0 < int(mask.sum()) < int((top_scores >= head.score_threshold).sum())  # NMS dropped some
    assert torch.equal(ours.mask, mask)
    assert torch.equal(ours.scores, torch.where(mask, best_scores, torch.zeros_like(best_scores)))
    assert torch.equal(ours.boxes, torch.gather(top_boxes, 1, best[..., None].expand(-1, -1, 5)) * mask[..., None])
