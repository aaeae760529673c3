"""What a run records beside its metrics: the method's name, the experimental protocol, the
world's fingerprint, and the console table."""

from __future__ import annotations

from typing import Any

from omegaconf import DictConfig

from latcoop.core.console import format_metric
from latcoop.core.fingerprint import world_fingerprint
from latcoop.latency.message_size import message_bytes
from latcoop.run.build import plain


def describe(cfg: DictConfig) -> str:
    """A method's full component set, e.g. ``bev_unet/disconet+syncnet/anchor`` (``+kd``: distilled from a teacher)."""
    distilled = "+kd" if cfg.model.get("teacher") else ""
    tag = f" [{cfg.tag}]" if cfg.get("tag") else ""
    compensator = f"{cfg.compensator.name}(bypassed)" if cfg.model.get("bypass_compensator") else cfg.compensator.name
    return f"{cfg.encoder.name}/{cfg.fuser.name}+{compensator}/{cfg.head.name}{distilled}{tag}"


def protocol(cfg: DictConfig, model: Any) -> dict[str, Any]:
    """The experimental protocol to record next to every metric (latency and pose-error models, the
    bytes per message, AP rules, data)."""
    metric = model.metrics["test"]
    data = plain(cfg.data)
    return {
        "channel": plain(cfg.channel),
        # of one message on one link, from the model config (latcoop.latency.message_size); null: not stated
        "bytes_per_message": message_bytes(cfg),
        "pose_error": plain(cfg.get("pose_error")) or {"name": "none"},
        "metric": metric.protocol() if hasattr(metric, "protocol") else {},
        "range_m": cfg.model.range_m,
        "gt_rule": data.get("gt_rule"),
        "history": data.get("history"),
        "data": data.get("name"),
        "world": world_fingerprint(data),
        # how much of each split the job read (1.0: all of it; an int: that many batches)
        "limit_batches": {split: plain(cfg.trainer.get(f"limit_{split}_batches", 1.0)) for split in ("train", "val", "test", "predict")},
    }


# Data keys that change how samples are loaded or supervised, not which scenes and frames they are;
# and frame_s, which the data module only checks (it admits one value: the fingerprints of results
# written before the key existed stay the same).
# (shuffle_seed orders the training samples; the world it draws them from is the same)
def print_results(results: dict[str, Any]) -> None:
    """A small results table on the console."""
    from rich.console import Console
    from rich.table import Table

    if not results["metrics"]:
        return
    console = Console()
    console.print(f"[bold]{results['method']}[/bold]  ({results['task']}, {results['wall_s']:.0f} s)")
    table = Table()
    table.add_column("metric")
    table.add_column("value", justify="right")
    # the headline metrics; per-latency and per-distance breakdowns stay in results.json / metrics.csv
    by_distance = {}
    for key, value in sorted(results["metrics"].items()):
        name = key.partition("/")[2]
        if name.startswith("ap@0.5/"):
            by_distance[name.split("/", 1)[1]] = value
        if "/" in name or "@tau" in name:
            continue
        table.add_row(key, format_metric(key, value))
    console.print(table)
    if by_distance:
        console.print("AP@0.5 by distance from the ego: " + " | ".join(f"{b} {100 * v:.1f}" for b, v in by_distance.items()))
