"""BEV AP against an independent shapely + numpy implementation and hand-made cases."""

import math

import numpy as np
import pytest
import torch
from helpers import box_polygon

from latcoop.core.errors import ConfigError, DataError
from latcoop.core.records import Detections
from latcoop.evaluation.metrics import BEVAveragePrecision


def _voc_ap(tp, n_gt):
    """VOC 2010+ all-point AP, written the classic way with explicit loops."""
    if n_gt == 0 or len(tp) == 0:
        return 0.0
    tp = np.asarray(tp, dtype=float)
    fp = 1 - tp
    tp_c, fp_c = np.cumsum(tp), np.cumsum(fp)
    rec = tp_c / n_gt
    prec = tp_c / np.maximum(tp_c + fp_c, np.finfo(float).eps)
    mrec = np.concatenate([[0.0], rec, [1.0]])
    mpre = np.concatenate([[0.0], prec, [0.0]])
    for i in range(len(mpre) - 2, -1, -1):
        mpre[i] = max(mpre[i], mpre[i + 1])
    idx = np.where(mrec[1:] != mrec[:-1])[0]
    return float(np.sum((mrec[idx + 1] - mrec[idx]) * mpre[idx + 1]))


def _oracle(frames, thresholds, sort):
    """frames: list of (det_boxes, det_scores, gt_boxes) numpy arrays, already unpadded."""
    out = {}
    for thr in thresholds:
        entries, n_gt = [], 0
        for f, (db, ds, gb) in enumerate(frames):
            n_gt += len(gb)
            gpolys = [box_polygon(g) for g in gb]
            used = [False] * len(gb)
            for i in sorted(range(len(ds)), key=lambda i: -ds[i]):
                p = box_polygon(db[i])
                best, best_j = -1.0, -1
                for j, g in enumerate(gpolys):
                    if used[j]:
                        continue
                    inter = p.intersection(g).area
                    iou = inter / (p.area + g.area - inter)
                    if iou > best:
                        best, best_j = iou, j
                hit = best >= thr
                if hit:
                    used[best_j] = True
                entries.append((f, -ds[i], int(hit)))
        if sort == "global":
            entries.sort(key=lambda e: e[1])
        else:
            entries.sort(key=lambda e: (e[0], e[1]))
        out[f"ap@{thr:g}"] = _voc_ap([e[2] for e in entries], n_gt)
    return out


def _random_batch(rng, b, m, d):
    gt = np.zeros((b, m, 5))
    gmask = rng.random((b, m)) < 0.7
    gt[..., :2] = rng.uniform(-20, 20, (b, m, 2))
    gt[..., 2] = rng.uniform(3.5, 5.0, (b, m))
    gt[..., 3] = rng.uniform(1.6, 2.2, (b, m))
    gt[..., 4] = rng.uniform(-math.pi, math.pi, (b, m))
    det = np.zeros((b, d, 5))
    src = rng.integers(0, m, (b, d))
    det = gt[np.arange(b)[:, None], src].copy()
    det[..., :2] += rng.normal(0, 0.6, (b, d, 2))
    det[..., 2:4] *= rng.uniform(0.8, 1.2, (b, d, 2))
    det[..., 4] += rng.normal(0, 0.2, (b, d))
    fp = rng.random((b, d)) < 0.3  # pure false positives somewhere else
    det[fp, :2] = rng.uniform(-20, 20, (fp.sum(), 2))
    dmask = rng.random((b, d)) < 0.8
    dmask[0] = False  # a frame with no detections
    scores = rng.random((b, d))
    return det, scores, dmask, gt, gmask


@pytest.mark.parametrize("sort", ["global", "frame"])
def test_matches_independent_implementation(sort):
    rng = np.random.default_rng(0)
    metric = BEVAveragePrecision(sort=sort)
    frames = []
    for b, m, d in ((3, 6, 10), (2, 4, 12), (4, 1, 5)):
        det, scores, dmask, gt, gmask = _random_batch(rng, b, m, d)
        metric.update(
            Detections(torch.tensor(det), torch.tensor(scores), torch.tensor(dmask)),
            torch.tensor(gt, dtype=torch.float32),
            torch.tensor(gmask),
        )
        for i in range(b):
            frames.append((det[i][dmask[i]], scores[i][dmask[i]], gt[i][gmask[i]]))
    ours = metric.compute()
    ref = _oracle(frames, (0.3, 0.5, 0.7), sort)
    assert set(ours) == {"ap@0.3", "ap@0.5", "ap@0.7"}
    for key, value in ref.items():
        assert abs(float(ours[key]) - value) < 1e-6, (key, float(ours[key]), value)
    assert 0.05 < ref["ap@0.5"] < 0.95  # a non-trivial case


def test_global_and_frame_sort_differ_on_a_crafted_case():
    gt = torch.tensor([[[0.0, 0, 4, 2, 0]], [[10.0, 0, 4, 2, 0]]])
    gmask = torch.ones(2, 1, dtype=torch.bool)
    far = [30.0, 30, 4, 2, 0]
    boxes = torch.tensor([[[0.0, 0, 4, 2, 0], far], [far, [10.0, 0, 4, 2, 0]]])
    scores = torch.tensor([[0.3, 0.0], [0.9, 0.8]])
    mask = torch.tensor([[True, False], [True, True]])
    results = {}
    for sort in ("global", "frame"):
        metric = BEVAveragePrecision(sort=sort)
        metric.update(Detections(boxes, scores, mask), gt, gmask)
        results[sort] = float(metric.compute()["ap@0.5"])
    # global ranking FP(0.9) TP(0.8) TP(0.3): the envelope is 2/3 everywhere
    assert results["global"] == pytest.approx(2 / 3)
    # frame ranking TP(0.3) | FP(0.9) TP(0.8): 0.5 * 1 + 0.5 * 2/3
    assert results["frame"] == pytest.approx(0.5 + 1 / 3)


def _det(boxes, scores, mask=None):
    boxes = torch.tensor(boxes, dtype=torch.float32).reshape(1, -1, 5)
    scores = torch.tensor(scores, dtype=torch.float32).reshape(1, -1)
    mask = torch.ones_like(scores, dtype=torch.bool) if mask is None else torch.tensor([mask])
    return Detections(boxes, scores, mask)


GT = torch.tensor([[[0.0, 0, 4, 2, 0.3], [8, 3, 4.5, 1.8, -1.0]]])
GMASK = torch.ones(1, 2, dtype=torch.bool)


def test_perfect_detections_give_one_and_none_give_zero():
    metric = BEVAveragePrecision()
    metric.update(_det(GT[0].tolist(), [0.9, 0.7]), GT, GMASK)
    assert all(float(v) == pytest.approx(1.0) for v in metric.compute().values())
    empty = BEVAveragePrecision()
    empty.update(
        Detections(torch.zeros(1, 0, 5), torch.zeros(1, 0), torch.zeros(1, 0, dtype=torch.bool)), GT, GMASK
    )
    assert all(float(v) == 0.0 for v in empty.compute().values())
    with pytest.warns(UserWarning):  # torchmetrics warns about compute before update
        assert all(float(v) == 0.0 for v in BEVAveragePrecision().compute().values())


def test_false_positive_ranked_above_true_positive():
    metric = BEVAveragePrecision(iou_thresholds=(0.5,))
    metric.update(_det([[20.0, 20, 4, 2, 0], GT[0, 0].tolist()], [0.9, 0.5]), GT[:, :1], GMASK[:, :1])
    assert float(metric.compute()["ap@0.5"]) == pytest.approx(0.5)


def test_frame_without_detections_counts_its_ground_truth():
    metric = BEVAveragePrecision()
    metric.update(_det(GT[0].tolist(), [0.9, 0.7]), GT, GMASK)
    metric.update(_det([[0.0, 0, 1, 1, 0]], [0.5], [False]), GT, GMASK)  # no real detections
    assert float(metric.compute()["ap@0.5"]) == pytest.approx(0.5)
    metric.reset()
    metric.update(_det(GT[0].tolist(), [0.9, 0.7]), GT, GMASK)
    assert float(metric.compute()["ap@0.5"]) == pytest.approx(1.0)


def test_duplicate_detection_is_a_false_positive_and_padding_gt_ignored():
    gt = torch.cat([GT, torch.zeros(1, 1, 5)], 1)
    gmask = torch.tensor([[True, True, False]])
    metric = BEVAveragePrecision(iou_thresholds=(0.5,))
    boxes = [GT[0, 0].tolist(), GT[0, 0].tolist(), GT[0, 1].tolist(), [0.0, 0, 0, 0, 0]]
    metric.update(_det(boxes, [0.9, 0.8, 0.7, 0.95], [True, True, True, False]), gt, gmask)
    assert float(metric.compute()["ap@0.5"]) == pytest.approx(_voc_ap([1, 0, 1], 2))


def test_protocol_and_bad_input():
    metric = BEVAveragePrecision(sort="frame")
    proto = metric.protocol()
    assert proto["iou_thresholds"] == [0.3, 0.5, 0.7] and proto["sort"] == "frame"
    with pytest.raises(ConfigError, match="sort"):
        BEVAveragePrecision(sort="per-frame")
    with pytest.raises(DataError, match=r"\(2, 2, 5\)"):
        metric.update(
            _det(GT[0].tolist(), [0.9, 0.7]), torch.zeros(2, 2, 5), torch.ones(2, 2, dtype=torch.bool)
        )


def test_states_concatenate_like_ddp_and_forward_keeps_accumulating():
    rng = np.random.default_rng(1)
    batches = [_random_batch(rng, 2, 5, 8) for _ in range(4)]
    args = [
        (Detections(torch.tensor(d), torch.tensor(s), torch.tensor(dm)), torch.tensor(g), torch.tensor(gm))
        for d, s, dm, g, gm in batches
    ]
    whole = BEVAveragePrecision()
    for a in args:
        whole.update(*a)
    left, right = BEVAveragePrecision(), BEVAveragePrecision()
    for a in args[:2]:
        left.update(*a)
    for a in args[2:]:
        right(*a)  # forward: per-batch value, and the global state keeps accumulating
    left.merge_state(right)  # what DDP's "cat" reduction does across ranks
    expected, merged = whole.compute(), left.compute()
    for key in expected:
        assert float(merged[key]) == pytest.approx(float(expected[key]))
    assert all(getattr(fx, "__name__", "") == "dim_zero_cat" for fx in whole._reductions.values())


@pytest.mark.parametrize("sort", ["global", "frame"])
def test_ap_by_distance_is_the_oracle_on_each_bins_boxes_alone(sort):
    """Each bin's AP equals the independent implementation fed only the detections and ground truth
    whose centre lies in that bin; the bins' ground-truth counts add up to all of it."""
    rng = np.random.default_rng(3)
    edges = [0.0, 8.0, 16.0]
    metric = BEVAveragePrecision(sort=sort, distance_bins=edges)
    frames = []
    for b, m, d in ((3, 6, 10), (2, 4, 12), (4, 3, 5)):
        det, scores, dmask, gt, gmask = _random_batch(rng, b, m, d)
        metric.update(Detections(torch.tensor(det), torch.tensor(scores), torch.tensor(dmask)), torch.tensor(gt, dtype=torch.float32), torch.tensor(gmask))
        for i in range(b):
            frames.append((det[i][dmask[i]], scores[i][dmask[i]], gt[i][gmask[i]]))
    ours = metric.compute()
    bounds = [(0.0, 8.0, "0-8m"), (8.0, 16.0, "8-16m"), (16.0, math.inf, "16m+")]
    total = 0
    for low, high, label in bounds:
        def inside(boxes, low=low, high=high):
            r = np.hypot(boxes[:, 0], boxes[:, 1])
            return (r >= low) & (r < high)

        binned = [(db[inside(db)], ds[inside(db)], gb[inside(gb)]) for db, ds, gb in frames]
        ref = _oracle(binned, (0.3, 0.5, 0.7), sort)
        for key, value in ref.items():
            assert abs(float(ours[f"{key}/{label}"]) - value) < 1e-6, (label, key, float(ours[f"{key}/{label}"]), value)
        count = sum(len(gb) for _, _, gb in binned)
        assert int(ours[f"gt/{label}"]) == count
        total += count
    assert total == sum(len(gb) for _, _, gb in frames)
    assert any(0.05 < float(ours[f"ap@0.5/{label}"]) < 0.95 for *_, label in bounds)
    assert metric.protocol()["distance_bins_m"] == edges


@pytest.mark.parametrize("edges", [[5.0, 10.0], [0.0, 10.0, 10.0], [0.0, 20.0, 10.0]])
def test_bad_distance_bins_are_config_errors(edges):
    with pytest.raises(ConfigError, match="distance_bins"):
        BEVAveragePrecision(distance_bins=edges)
