"""The anchor head: shapes, anchor assignment (against shapely), overfitting, config wiring."""

import math
from pathlib import Path

import pytest
import shapely
import torch
import torch.nn.functional as F
from helpers import box_polygon
from omegaconf import OmegaConf

from latcoop.components.heads.anchor import AnchorHead
from latcoop.core import registry
from latcoop.core.errors import ConfigError, DataError
from latcoop.geometry.iou import rotated_iou

RANGE, CELLS, WIDTHS, C = 16.0, 32, [4, 8, 16], 16
ROOT = Path(__file__).resolve().parents[2]


def _head(**kw):
    args = dict(channels=C, skip_channels=WIDTHS, stride=8, range_m=RANGE, cell=1.0, output_stride=2)
    args.update(kw)
    return AnchorHead(**args)


def _inputs(b, occ=None):
    if occ is None:
        occ = torch.rand(b, 1, CELLS, CELLS)
    skips = [F.avg_pool2d(occ, 2**i).repeat(1, w, 1, 1) for i, w in enumerate(WIDTHS)]
    return F.avg_pool2d(occ, 8).repeat(1, C, 1, 1), skips


GT = torch.tensor(
    [
        [[3.0, 4.0, 4.5, 2.0, 0.3], [-8, -6, 4.2, 1.9, 1.4], [0, 0, 0, 0, 0]],
        [[10.0, -3, 4.6, 2.1, -0.2], [-2, 9, 4.4, 1.8, 2.5], [0, 0, 0, 0, 0]],
    ]
)
GT_MASK = torch.tensor([[True, True, False], [True, True, False]])


def _raster(gt, mask):
    """Occupancy of the boxes on the 32 x 32 grid (cell centres inside a box), via shapely."""
    centres = (torch.arange(CELLS) + 0.5) - RANGE
    occ = torch.zeros(gt.shape[0], 1, CELLS, CELLS)
    for b in range(gt.shape[0]):
        polys = [box_polygon(box) for box, ok in zip(gt[b].tolist(), mask[b].tolist(), strict=True) if ok]
        for r, y in enumerate(centres.tolist()):
            for c, x in enumerate(centres.tolist()):
                occ[b, 0, r, c] = float(any(p.covers(shapely.Point(x, y)) for p in polys))
    return occ


def test_forward_and_decode_shapes():
    head = _head(score_threshold=0.0, max_detections=7).eval()
    raw = head(*_inputs(3))
    assert raw["cls"].shape == (3, 2 * 2, 16, 16) and raw["reg"].shape == (3, 2 * 6, 16, 16)
    det = head.decode(raw)
    assert det.boxes.shape == (3, 7, 5) and det.scores.shape == (3, 7) and det.mask.shape == (3, 7)
    assert det.mask.all()  # threshold 0 keeps plenty of candidates
    assert (det.scores[:, :-1] >= det.scores[:, 1:]).all()  # sorted by score
    strict = _head(score_threshold=0.999).eval().decode(raw)
    assert strict.boxes.shape[1] <= 7 and not strict.boxes[~strict.mask].any()


def test_every_ground_truth_gets_a_positive_anchor_and_ious_follow_thresholds():
    head = _head()
    anchors = head.anchor_grid(16, 16, torch.zeros(1))
    assert anchors.shape == (16 * 16 * 2, 5)
    # anchor centres sit on output-cell centres: x = -range + (c + 0.5) * 2 cells
    torch.testing.assert_close(anchors[0, :2], torch.tensor([-15.0, -15.0]))
    torch.testing.assert_close(anchors[2, :2], torch.tensor([-13.0, -15.0]))
    gen = torch.Generator().manual_seed(0)
    # awkward ground truth: headings between the anchors', small and large cars, near the border
    gt = torch.tensor(
        [[[0.3, 0.7, 3.0, 1.5, math.pi / 4], [-14.5, 14.8, 6.0, 2.5, 2.0], [7.0, -9.0, 4.5, 2.0, -1.2]]]
    ).repeat(2, 1, 1)
    gt[1, :, :2] += torch.rand(3, 2, generator=gen)
    mask = torch.ones(2, 3, dtype=torch.bool)
    mask[1, 2] = False
    positive, negative, matched = head.assign(anchors, gt, mask)
    for b in range(2):
        for m in range(3):
            has = (positive[b] & (matched[b] == m)).any()
            assert bool(has) == bool(mask[b, m])
    assert not (positive & negative).any()
    # oracle IoUs from shapely decide the thresholded labels
    polys = [box_polygon(a) for a in anchors.tolist()]
    for b in range(2):
        gts = [box_polygon(g) for g, ok in zip(gt[b].tolist(), mask[b].tolist(), strict=True) if ok]
        best = torch.tensor([max(p.intersection(g).area / p.union(g).area for g in gts) for p in polys])
        assert (positive[b][best >= head.pos_iou + 1e-6]).all()
        assert (negative[b] == ((best < head.neg_iou - 1e-6) & ~positive[b]))[
            (best - head.neg_iou).abs() > 1e-6
        ].all()


@pytest.mark.parametrize("loc_loss", ["corner", "smooth_l1"])
def test_overfits_one_batch_and_decode_recovers_the_boxes(loc_loss):
    torch.manual_seed(0)
    occ = _raster(GT, GT_MASK)
    fused, skips = _inputs(2, occ)
    head = _head(loc_loss=loc_loss, score_threshold=0.3)
    opt = torch.optim.Adam(head.parameters(), lr=1e-2)
    losses = []
    for _ in range(60):
        loss = head.loss(head(fused, skips), GT, GT_MASK)
        opt.zero_grad()
        loss["loss"].backward()
        opt.step()
        losses.append(float(loss["loss"].detach()))
    assert set(loss) == {"loss", "cls", "loc"}
    assert losses[-1] < 0.2 * losses[0]
    det = head.eval().decode(head(fused, skips))
    for b in range(2):
        iou = rotated_iou(det.boxes[b][det.mask[b]], GT[b][GT_MASK[b]])
        assert iou.shape[0] >= 2
        assert (iou.max(0).values > 0.5).all(), iou


def test_no_ground_truth_gives_finite_loss_with_gradient():
    head = _head()
    raw = head(*_inputs(2))
    loss = head.loss(raw, torch.zeros(2, 0, 5), torch.zeros(2, 0, dtype=torch.bool))
    loss["loss"].backward()
    assert torch.isfinite(loss["loss"]) and float(loss["loc"].detach()) == 0.0


def test_works_on_the_bev_unet_encoder_skips():
    from latcoop.components.encoders.bev_unet import BevUNetEncoder

    encoder = BevUNetEncoder(in_channels=2, widths=WIDTHS, channels=C)
    out = encoder(torch.rand(2, 2, CELLS, CELLS))
    for output_stride in (1, 2, 4, 8):
        raw = _head(output_stride=output_stride)(out.feature, out.skips)
        assert raw["cls"].shape[-1] == CELLS // output_stride


def test_bad_input_names_the_shapes():
    head = _head()
    fused, skips = _inputs(2)
    with pytest.raises(DataError, match=r"\[2, 8, 4, 4\]"):
        head(fused[:, :8], skips)
    with pytest.raises(DataError, match=r"\[2, 8, 16, 16\]"):
        head(fused, [skips[0], skips[1][:, :3], skips[2]])
    with pytest.raises(ConfigError, match="output_stride"):
        _head(output_stride=3)
    with pytest.raises(ConfigError, match="loc_loss"):
        _head(loc_loss="iou")


def test_yaml_preset_builds_two_car_anchors_a_quarter_turn_apart():
    # (its keys against AnchorHead's arguments: foundation/test_component_contract.py)
    cfg = OmegaConf.load(ROOT / "conf/head/anchor.yaml")
    root = OmegaConf.create(
        {
            "head": cfg,
            "encoder": {"channels": C, "widths": WIDTHS, "stride": 8},
            "data": {"grid": {"range": RANGE, "cell": 1.0}},
        }
    )
    head = registry.build("head", OmegaConf.to_container(root.head, resolve=True))
    assert isinstance(head, AnchorHead)
    assert head.num_anchors == 2 and head.anchor_shapes[1, 2] == pytest.approx(math.pi / 2)
