"""The jobs behind `latcoop fit|validate|test|predict`: one composed config in, one run folder out."""

from __future__ import annotations

import csv
import hashlib
import io
import json
import logging
import platform
import time
import warnings
from pathlib import Path
from typing import Any, Optional

import lightning as L
import torch
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from lightning.pytorch.utilities.model_summary import get_human_readable_count
from lightning.pytorch.utilities.rank_zero import rank_zero_only
from omegaconf import DictConfig, OmegaConf

from latcoop.core.errors import ConfigError
from latcoop.core.files import atomic_write_text
from latcoop.latency.message_size import message_bytes
from latcoop.model.checkpoints import check_fits, load_checkpoint
from latcoop.model.pipelines.intermediate import MOTION_ORACLES, oracle_mode
from latcoop.model.predictions import write_predictions
from latcoop.run.build import build_datamodule, build_model, build_trainer, plain
from latcoop.run.callbacks.command_line import StoreOverrides
from latcoop.run.callbacks.throughput import run_speed
from latcoop.run.checkpoint_config import with_checkpoint_config
from latcoop.run.fit_config import (
    check_frozen_parts_load,
    check_no_bypass,
    check_root_keys,
    with_learnable_latency,
)

log = logging.getLogger("latcoop")


def run(cfg: DictConfig) -> dict[str, Any]:
    """Run ``cfg.task`` and return its results (also written to ``results.json`` in the run folder)."""
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    task = cfg.task
    _quiet_duplicate_logs()
    check_root_keys(cfg)
    if task != "fit" and not cfg.ckpt_path and not cfg.get("untrained", False):
        raise ConfigError(
            f"latcoop {task} needs a trained model: pass ckpt_path=<run folder>/checkpoints/last.ckpt "
            "(not ckpt= or +ckpt_path=). To evaluate an untrained model on purpose, pass untrained=true."
        )
    # read once: its config (evaluation), its tensors' fit to the model, its step (a resume)
    checkpoint = load_checkpoint(cfg.ckpt_path) if cfg.ckpt_path else None
    if checkpoint is not None and task != "fit":
        cfg = with_checkpoint_config(cfg, checkpoint, cfg.ckpt_path, HydraConfig.get().overrides.task)
    if task == "fit":
        check_no_bypass(cfg)
        cfg = with_learnable_latency(cfg, HydraConfig.get().overrides.task)
        if cfg.trainer.get("max_epochs") == 0:
            log.warning("trainer.max_epochs=0: nothing is trained; the run validates%s the initial weights.",
                        " and tests" if cfg.get("test_after_fit", True) else "")
    if not isinstance(cfg.seed, int) or isinstance(cfg.seed, bool) or not 0 <= cfg.seed < 2**32:
        raise ConfigError(f"seed={cfg.seed!r}: it must be an integer in [0, 2**32), e.g. seed=1.")
    L.seed_everything(cfg.seed, workers=True, verbose=False)
    if cfg.deterministic:
        torch.use_deterministic_algorithms(True, warn_only=True)
    if rank_zero_only.rank == 0:  # under DDP every rank may run this job; one writes the folder
        atomic_write_text(run_dir / "config.yaml", OmegaConf.to_yaml(cfg, resolve=True))

    datamodule = build_datamodule(cfg)
    model = build_model(cfg, warm_start=checkpoint is None or task == "fit")  # resuming needs init_lr_scale's groups
    if checkpoint is not None:
        check_fits(model, checkpoint["state_dict"], cfg.ckpt_path)
    elif task == "fit":  # a resumed fit restores every tensor from its checkpoint
        check_frozen_parts_load(model, cfg.model.get("init_from"))
    earlier_metrics = _metrics_before_resume(run_dir, cfg.ckpt_path, checkpoint) if task == "fit" else None
    quiet = not cfg.get("verbose", False)
    if quiet:
        _quiet_lightning()
    trainer = build_trainer(cfg)
    if task == "fit":  # every checkpoint keeps this command line: evaluating one recomposes it
        trainer.callbacks.append(StoreOverrides(list(HydraConfig.get().overrides.task)))
    check_launch(trainer)
    trainable = sum(p.numel() for p in model.parameters() if p.requires_grad)
    total = sum(p.numel() for p in model.parameters())
    log.info("%s: %s | %s parameters (%s trainable) | run folder %s", task, describe(cfg),
             get_human_readable_count(total), get_human_readable_count(trainable), run_dir)
    start = time.perf_counter()
    metrics: dict[str, float] = {}
    ckpt_path: Optional[str] = cfg.ckpt_path
    # Lightning loads checkpoints with tensors and plain data only, as latcoop.model.checkpoints does
    if task == "fit":
        trainer.fit(model, datamodule=datamodule, ckpt_path=ckpt_path, weights_only=True)
        metrics.update(_scalars(trainer.callback_metrics, ("val/",)))
        if cfg.get("test_after_fit", True) and not trainer.fast_dev_run:
            best = _best_checkpoint(trainer)
            metrics.update(_scalars(_first(trainer.test(model, datamodule=datamodule, ckpt_path=best, weights_only=True, verbose=not quiet)), ("test/",)))
    elif task == "validate":
        metrics.update(_scalars(_first(trainer.validate(model, datamodule=datamodule, ckpt_path=ckpt_path, weights_only=True, verbose=not quiet)), ("val/",)))
    elif task == "test":
        metrics.update(_scalars(_first(trainer.test(model, datamodule=datamodule, ckpt_path=ckpt_path, weights_only=True, verbose=not quiet)), ("test/",)))
    elif task == "predict":
        batches = trainer.predict(model, datamodule=datamodule, ckpt_path=ckpt_path, weights_only=True)
        if trainer.is_global_zero:  # one record per ego frame, for pictures (latcoop show)
            write_predictions(run_dir, batches, describe(cfg), OmegaConf.to_container(cfg.channel, resolve=True))
    results = {
        "task": task,
        "method": describe(cfg),
        "components": {g: cfg[g].get("name") for g in ("encoder", "compensator", "fuser", "head")},
        "metrics": metrics,
        "protocol": protocol(cfg, model),
        "speed": run_speed(trainer),
        "ckpt_path": ckpt_path,
        "wall_s": round(time.perf_counter() - start, 2),
        "machine": f"{platform.node()} {platform.processor() or platform.machine()}, torch {torch.__version__}",
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
    }
    if trainer.is_global_zero:
        if earlier_metrics:  # after fit and test: the CSV logger rewrites the file while it runs
            _merge_metrics(run_dir / "metrics.csv", earlier_metrics)
        atomic_write_text(run_dir / "results.json", json.dumps(results, indent=2))
        print_results(results)
    return results


def check_launch(trainer: L.Trainer) -> None:
    """Plain DDP re-runs the command line per GPU: inside a local multirun that would re-run the sweep."""
    from lightning.pytorch.strategies.launchers.subprocess_script import _SubprocessScriptLauncher

    launcher = getattr(trainer.strategy, "launcher", None)
    if isinstance(launcher, _SubprocessScriptLauncher) and HydraConfig.get().mode == RunMode.MULTIRUN:
        raise ConfigError(
            f"This trainer's DDP strategy starts its {trainer.num_devices} processes by re-running the command "
            "line, which inside a multirun (-m) would re-run the whole sweep in every process. Use "
            "trainer=ddp_spawn for a local sweep, or hydra/launcher=submitit_slurm (one SLURM task per GPU), "
            "or run the points one by one (docs/scaling.md)."
        )


def _quiet_lightning() -> None:
    """Hide Lightning's notices (GPU/TPU lines, tips, ``limit_*`` echoes, restores) and warnings that
    do not concern a latcoop user; ``verbose=true`` shows them. Warnings about the user's run stay."""
    for name in ("lightning.pytorch.utilities.rank_zero", "lightning.fabric.utilities.rank_zero"):
        logging.getLogger(name).setLevel(logging.WARNING)
    # the run folder already holds latcoop's config.yaml when the CSV logger starts: not stale logs
    warnings.filterwarnings("ignore", message=r"Experiment logs directory .* exists and is not empty")
    warnings.filterwarnings("ignore", message=r".*isinstance\(treespec, LeafSpec\)", category=DeprecationWarning)
    warnings.filterwarnings("ignore", message=r".*LeafSpec.*is deprecated")
    # evaluating a checkpoint from another run folder: Lightning notes it will not reload that folder's bookkeeping
    warnings.filterwarnings("ignore", message=r"The dirpath has changed from")
    # model.freeze puts the frozen parts in eval mode on purpose (no dropout, fixed statistics)
    warnings.filterwarnings("ignore", message=r"Found \d+ module\(s\) in eval mode at the start of training")


def _metrics_before_resume(run_dir: Path, ckpt_path: Optional[str], checkpoint: Optional[dict]) -> Optional[list[dict[str, str]]]:
    """Rows of the run folder's metrics.csv up to the checkpoint a resume starts from (Lightning's CSV
    logger deletes the file when it starts in a non-empty folder; they are written back after fit)."""
    metrics_file = run_dir / "metrics.csv"
    if checkpoint is None or not metrics_file.is_file() or run_dir.resolve() not in Path(ckpt_path).resolve().parents:
        return None
    step = int(checkpoint.get("global_step", 0))
    with metrics_file.open(newline="") as file:
        rows = list(csv.DictReader(file))
    # Rows the killed run logged after its checkpoint are logged again by the resumed run.
    return [r for r in rows if r.get("step", "") == "" or int(float(r["step"])) < step]


def _merge_metrics(metrics_file: Path, earlier: list[dict[str, str]]) -> None:
    rows = []
    if metrics_file.is_file():
        with metrics_file.open(newline="") as file:
            rows = list(csv.DictReader(file))
    keys = sorted({k for r in earlier + rows for k in r})
    lines = io.StringIO()
    writer = csv.DictWriter(lines, fieldnames=keys)
    writer.writeheader()
    writer.writerows(earlier + rows)
    atomic_write_text(metrics_file, lines.getvalue())


def _quiet_duplicate_logs() -> None:
    """Lightning adds its own console handler at import; Hydra's root handlers already print."""
    for name in ("lightning", "lightning.pytorch", "lightning.fabric"):
        logger = logging.getLogger(name)
        for handler in list(logger.handlers):
            if isinstance(handler, logging.StreamHandler) and not isinstance(handler, logging.FileHandler):
                logger.removeHandler(handler)


def describe(cfg: DictConfig) -> str:
    """A method's full component set, e.g. ``bev_unet/disconet+syncnet/anchor`` (``+kd``: distilled from a teacher)."""
    distilled = "+kd" if cfg.model.get("teacher") else ""
    mode = oracle_mode(cfg.model.get("oracle"))
    fraction = f" x{mode:g}" if isinstance(mode, float) else ""  # part of the way to the target
    oracle = "" if not mode else f"+oracle({mode})" if mode in MOTION_ORACLES else f"+oracle({cfg.data.get('supervision', 'current')}{fraction})"
    tag = f" [{cfg.tag}]" if cfg.get("tag") else ""
    compensator = f"{cfg.compensator.name}(bypassed)" if cfg.model.get("bypass_compensator") else cfg.compensator.name
    return f"{cfg.encoder.name}/{cfg.fuser.name}+{compensator}/{cfg.head.name}{distilled}{oracle}{tag}"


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
    }


# Data keys that change how samples are loaded or supervised, not which scenes and frames they are;
# and frame_s, which the data module only checks (it admits one value: the fingerprints of results
# written before the key existed stay the same).
# (shuffle_seed orders the training samples; the world it draws them from is the same)
_LOADING_KEYS = ("batch_size", "num_workers", "cache_dir", "supervision", "frame_s", "shuffle_seed")


def world_fingerprint(data: dict[str, Any]) -> str:
    """``<data name>-<hash>`` of the data config minus its loading keys: runs on different worlds
    (tiny, default, a changed town or split) get different fingerprints."""
    kept = {k: v for k, v in data.items() if k not in _LOADING_KEYS}
    digest = hashlib.sha1(json.dumps(kept, sort_keys=True, default=str).encode()).hexdigest()[:12]
    return f"{data.get('name', 'data')}-{digest}"


def _best_checkpoint(trainer: L.Trainer) -> Optional[str]:
    return getattr(trainer.checkpoint_callback, "best_model_path", "") or None


def _first(results: list[dict]) -> dict:
    return results[0] if results else {}


def _scalars(metrics: Any, prefixes: tuple[str, ...]) -> dict[str, float]:
    return {k: float(v) for k, v in dict(metrics).items() if k.startswith(prefixes) and torch.as_tensor(v).numel() == 1}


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
        table.add_row(key, f"{value:.4f}")
    console.print(table)
    if by_distance:
        console.print("AP@0.5 by distance from the ego: " + " | ".join(f"{b} {100 * v:.1f}" for b, v in by_distance.items()))
