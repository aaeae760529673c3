"""A run's saved predictions (``predictions.pt``, written by ``latcoop predict``): one record per
ego frame with its detections, its ground truth, each link's latency and where the frame comes from
(scene, t, ego, sample index), so pictures need no model.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from latcoop.core.errors import DataError
from latcoop.core.files import atomic_torch_save
from latcoop.core.records import CollabBatch, Detections

FORMAT = "latcoop-predictions/1"
log = logging.getLogger("latcoop")


def link_maps(out: dict[str, Any], targets: dict[str, Any]) -> dict[str, torch.Tensor]:
    """Per present link, channel-reduced maps [E, h, w] of a feature compensator's work: the norm of
    the stale feature, of the estimate and of the true current feature, the norms of the estimate's
    and the stale feature's errors, the confidence M and the moving cells where they exist."""
    stale, estimate, true = out["stale"].detach(), out["estimate"].feature.detach(), targets["feature"]
    maps = {
        "stale": stale.norm(dim=1), "estimate": estimate.norm(dim=1), "true": true.norm(dim=1),
        "stale_error": (stale - true).norm(dim=1), "estimate_error": (estimate - true).norm(dim=1),
    }
    if out["estimate"].confidence is not None:
        maps["confidence"] = out["estimate"].confidence.detach()[:, 0]
    if targets.get("moving") is not None:
        maps["moving"] = targets["moving"][:, 0]
    return {key: value.to(torch.float16).cpu() for key, value in maps.items()}


def batch_records(batch: CollabBatch, det: Detections, links: dict[str, torch.Tensor] | None = None) -> list[dict[str, Any]]:
    """One record per ego frame of a batch: real detections and ground truth only, on the CPU, and
    the ``link_maps`` of the frame's present links (by neighbour slot) when there are any."""
    cpu = {name: value.detach().cpu() for name, value in (
        ("boxes", det.boxes.float()), ("scores", det.scores.float()), ("mask", det.mask.bool()), ("gt_boxes", batch.gt_boxes.float()),
        ("gt_mask", batch.gt_mask.bool()), ("tau", batch.tau), ("delivered", batch.neighbour_mask.bool()))}
    link_frame, link_slot = cpu["delivered"].nonzero(as_tuple=True)  # the order of the E links
    meta = batch.meta or {}
    index = meta.get("index", torch.arange(len(cpu["boxes"])))
    keys = {key: meta[key] for key in ("scene", "t", "ego") if key in meta}
    records = []
    for b in range(len(cpu["boxes"])):  # bookkeeping after the forward pass, not inside it
        keep, real = cpu["mask"][b], cpu["gt_mask"][b]
        records.append({
            "index": int(index[b]),
            **{key: int(value[b]) for key, value in keys.items()},
            "boxes": cpu["boxes"][b][keep],
            "scores": cpu["scores"][b][keep],
            "gt_boxes": cpu["gt_boxes"][b][real],
            "tau": cpu["tau"][b],
            "delivered": cpu["delivered"][b],
        })
        if links is not None:
            mine = link_frame == b
            records[-1]["links"] = {"slot": link_slot[mine], **{key: value[mine] for key, value in links.items()}}
    return records


@dataclass
class Predictions:
    """The frames of one run's predictions and the run they came from."""

    path: Path
    frames: list[dict[str, Any]]
    method: str
    channel: str

    def __post_init__(self) -> None:
        self._by_index = {record["index"]: record for record in self.frames}

    def frame(self, index: int) -> dict[str, Any]:
        """The record of dataset sample ``index``."""
        if index in self._by_index:
            return self._by_index[index]
        raise DataError(
            f"Frame {index} is not in {self.path}: it holds sample indices {self.frames[0]['index']}..{self.frames[-1]['index']}."
        )


def write_predictions(run_dir: Path, batches: list[list[dict[str, Any]]], method: str, channel: dict[str, Any]) -> Path:
    """Write ``run_dir/predictions.pt`` (atomically): every batch's records in sample order, the
    method and the channel they were predicted under."""
    records = sorted((record for batch in batches for record in batch), key=lambda r: r["index"])
    # whole-frame delays (continuous false, the default) are not worth a word in the label
    settings = ", ".join(
        f"{k}={v}" for k, v in channel.items()
        if k not in ("name", "seed") and v is not None and not (k == "continuous" and not v)
    )
    label = f"{channel.get('name')}({settings})" if settings else str(channel.get("name"))
    path = atomic_torch_save(Path(run_dir) / "predictions.pt", {"format": FORMAT, "method": method, "channel": label, "frames": records})
    log.info("%d ego frames -> %s (draw them: latcoop show %s)", len(records), path, run_dir)
    return path


def load_predictions(path: str | Path) -> Predictions:
    """Read a predictions file, or the one inside a run folder; one-line DataError if it cannot be."""
    path = Path(path)
    if path.is_dir():
        path = path / "predictions.pt"
    if not path.is_file():
        raise DataError(f"No predictions file at {path}: write one with `latcoop predict ckpt_path=<checkpoint>` and pass its run folder.")
    try:
        content = torch.load(path, weights_only=True)
    except Exception as err:  # a corrupt or foreign file
        raise DataError(f"{path} is not readable as a predictions file ({type(err).__name__}).") from err
    if not isinstance(content, dict) or content.get("format") != FORMAT or not content.get("frames"):
        raise DataError(f"{path} is not a {FORMAT} file (an older `latcoop predict` wrote it?): predict again with this latcoop.")
    return Predictions(path, content["frames"], str(content.get("method", "")), str(content.get("channel", "")))
