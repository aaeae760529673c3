"""One BEV panel of one ego frame: the ego's grid, the neighbours' received grids warped into the
ego frame, ground truth, and detections coloured by their outcome in the AP matching."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from latcoop.evaluation.metrics import match_outcomes
from latcoop.geometry.boxes import corners

# Outcome colours, also the patches' gid (tests read them back from the figure).
COLOURS = {"tp": "tab:green", "fp": "tab:red", "missed": "tab:orange", "found": "0.35"}
LABELS = {"tp": "true positive", "fp": "false positive", "missed": "missed ground truth", "found": "ground truth (found)"}
EGO_RGB, NEIGHBOUR_RGB = (0.12, 0.12, 0.12), (0.45, 0.65, 1.0)


@dataclass
class Panel:
    """What one panel draws: grids [H, W] (occupied cells), boxes [N, 5] in the ego frame."""

    title: str
    ego: np.ndarray
    neighbours: np.ndarray
    boxes: torch.Tensor
    scores: torch.Tensor
    gt_boxes: torch.Tensor


def sample_grids(sample: dict[str, torch.Tensor], range_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(ego's occupied cells [H, W], the neighbours' newest received grids warped into the ego frame
    and merged [H, W]) of one dataset sample."""
    from latcoop.geometry.warp import warp_to_ego

    delivered = sample["neighbour_mask"].bool()
    ego = sample["ego_bev"].amax(0).cpu().numpy()
    if not delivered.any():
        return ego, np.zeros_like(ego)
    newest = sample["history_bev"][delivered, -1]
    warped = warp_to_ego(newest, sample["history_pose"][delivered, -1], range_m, mode="nearest")
    return ego, warped.amax((0, 1)).cpu().numpy()


def outcomes(panel: Panel, iou: float, score_min: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(kept detections, their true-positive flags, ground-truth found flags): the AP matching of
    ``latcoop.evaluation.metrics`` at ``iou`` on the detections scoring at least ``score_min``."""
    keep = panel.scores >= score_min
    boxes, scores = panel.boxes[keep], panel.scores[keep]
    tp, found = match_outcomes(
        boxes[None], scores[None], torch.ones(1, len(scores), dtype=torch.bool),
        panel.gt_boxes[None], torch.ones(1, len(panel.gt_boxes), dtype=torch.bool), iou,
    )
    return keep.numpy(), tp[0].numpy(), found[0].numpy()


def draw_panel(ax: Any, panel: Panel, range_m: float, iou: float, score_min: float) -> dict[str, int]:
    """Draw ``panel`` on ``ax``; returns the count of each outcome."""
    from matplotlib.patches import Polygon

    image = np.ones((*panel.ego.shape, 3))
    image[panel.neighbours > 0] = NEIGHBOUR_RGB
    image[panel.ego > 0] = EGO_RGB
    ax.imshow(image, origin="lower", extent=[-range_m, range_m, -range_m, range_m], interpolation="nearest")
    keep, tp, found = outcomes(panel, iou, score_min)
    styled = [(box, "found" if hit else "missed") for box, hit in zip(panel.gt_boxes.numpy(), found, strict=True)]
    styled += [(box, "tp" if hit else "fp") for box, hit in zip(panel.boxes[keep].numpy(), tp, strict=True)]
    for box, kind in styled:
        truth = kind in ("found", "missed")
        ax.add_patch(Polygon(corners(torch.as_tensor(box)).numpy(), closed=True, fill=False, gid=kind,
                             ec=COLOURS[kind], lw=1.0 if kind == "found" else 1.8, ls="--" if truth else "-", zorder=3 if truth else 4))
    ax.set_xlim(-range_m, range_m)
    ax.set_ylim(-range_m, range_m)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, ego frame at t)")
    ax.set_ylabel("y (m)")
    counts = {kind: sum(1 for _, k in styled if k == kind) for kind in COLOURS}
    ax.set_title(f"{panel.title}\nTP {counts['tp']}  FP {counts['fp']}  missed {counts['missed']}", fontsize=9)
    return counts


def legend(fig: Any) -> None:
    """One legend for every panel of a figure: outcomes and grids."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [Line2D([], [], color=COLOURS[k], lw=1.8, ls="--" if k in ("found", "missed") else "-", label=LABELS[k]) for k in COLOURS]
    handles += [Patch(color=EGO_RGB, label="ego's occupied cells"), Patch(color=NEIGHBOUR_RGB, label="neighbours' received cells (warped)")]
    fig.legend(handles=handles, loc="lower center", ncol=6, fontsize=8, frameon=False)
