"""Detections are coloured by the AP matching: a hand-made frame with one true positive, one false
positive and one missed car, checked against shapely's IoU and the AP metric itself."""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import torch  # noqa: E402
from helpers import box_polygon  # noqa: E402
from matplotlib.colors import to_rgba  # noqa: E402
from PIL import Image  # noqa: E402

from latcoop.core.records import Detections  # noqa: E402
from latcoop.evaluation.metrics import BEVAveragePrecision  # noqa: E402
from latcoop.reporting.pictures.bev import COLOURS, Panel, draw_panel, legend, outcomes  # noqa: E402

GT = torch.tensor([[10.0, 5.0, 4.5, 2.0, 0.3], [-12.0, -8.0, 4.5, 2.0, 0.0]])
DETECTED = torch.tensor([[10.4, 5.1, 4.4, 2.0, 0.35],   # on the first car: a true positive
                         [0.0, 20.0, 4.5, 2.0, 0.0],    # on no car: a false positive
                         [-12.0, -8.0, 4.5, 2.0, 0.0]])  # on the second car, but below score_min
SCORES = torch.tensor([0.9, 0.8, 0.1])


def panel() -> Panel:
    grid = np.zeros((64, 64))
    return Panel("hand-made", grid, grid, DETECTED, SCORES, GT)


def test_the_frame_has_one_of_each_outcome_by_shapely_iou():
    iou = [box_polygon(d).intersection(box_polygon(GT[0])).area / box_polygon(d).union(box_polygon(GT[0])).area for d in DETECTED[:2]]
    assert iou[0] > 0.5 and iou[1] == 0.0  # the oracle: one hit, one miss of the first car
    keep, tp, found = outcomes(panel(), iou=0.5, score_min=0.3)
    assert keep.tolist() == [True, True, False] and tp.tolist() == [True, False] and found.tolist() == [True, False]


def test_the_colours_agree_with_the_ap_metric():
    fig, ax = plt.subplots()
    counts = draw_panel(ax, panel(), 32.0, iou=0.5, score_min=0.3)
    assert counts == {"tp": 1, "fp": 1, "missed": 1, "found": 1}
    drawn = {p.get_gid(): p for p in ax.patches}
    assert drawn["tp"].get_edgecolor() == to_rgba(COLOURS["tp"]) and drawn["fp"].get_edgecolor() == to_rgba(COLOURS["fp"])
    assert np.allclose(drawn["tp"].get_xy()[:4].mean(0), DETECTED[0, :2]) and np.allclose(drawn["fp"].get_xy()[:4].mean(0), DETECTED[1, :2])
    assert np.allclose(drawn["missed"].get_xy()[:4].mean(0), GT[1, :2])
    # the AP metric on the drawn detections: precision 1 at recall 1/2, then a false positive
    metric = BEVAveragePrecision(iou_thresholds=[0.5])
    metric.update(Detections(DETECTED[None, :2], SCORES[None, :2], torch.ones(1, 2, dtype=torch.bool)), GT[None], torch.ones(1, 2, dtype=torch.bool))
    assert float(metric.compute()["ap@0.5"]) == pytest.approx(counts["tp"] / len(GT))
    legend(fig)
    buffer = io.BytesIO()
    fig.set_size_inches(4, 3)
    fig.savefig(buffer, format="png", dpi=50)
    plt.close(fig)
    assert Image.open(buffer).format == "PNG" and Image.open(buffer).size == (200, 150)
