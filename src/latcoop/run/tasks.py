"""The jobs behind `latcoop fit|validate|test|predict|stream`: one composed config in, one run folder out."""

from __future__ import annotations

import csv
import io
import json
import logging
import platform
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import lightning as L
import torch
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from lightning.pytorch.utilities.model_summary import get_human_readable_count
from lightning.pytorch.utilities.rank_zero import rank_zero_only
from omegaconf import DictConfig, OmegaConf, open_dict

from latcoop.core.errors import ConfigError, DataError
from latcoop.core.files import atomic_write_text
from latcoop.model.checkpoints import check_fits, load_checkpoint, stored_config
from latcoop.model.predictions import write_predictions
from latcoop.model.zoo import resolve
from latcoop.run.build import build_datamodule, build_model, build_trainer
from latcoop.run.callbacks.command_line import StoreOverrides
from latcoop.run.callbacks.throughput import run_speed
from latcoop.run.checkpoint_config import with_checkpoint_config
from latcoop.run.fit_config import (
    check_frozen_parts_load,
    check_learning_rate,
    check_no_bypass,
    check_root_keys,
    with_learnable_latency,
)
from latcoop.run.results import describe, print_results, protocol

log = logging.getLogger("latcoop")


@dataclass
class Job:
    """What every job builds from its config: the run folder, data module, model and trainer."""

    cfg: DictConfig
    run_dir: Path
    datamodule: L.LightningDataModule
    model: Any
    trainer: L.Trainer
    quiet: bool
    start: float = field(default_factory=time.perf_counter)


def run(cfg: DictConfig) -> dict[str, Any]:
    """Run ``cfg.task`` and return its results (also written to ``results.json`` in the run folder)."""
    _quiet_duplicate_logs()
    check_root_keys(cfg)
    return fit(cfg) if cfg.task == "fit" else evaluate(cfg)


def fit(cfg: DictConfig) -> dict[str, Any]:
    """``latcoop fit``: train (or resume from ``ckpt_path``), then test the best checkpoint."""
    check_no_bypass(cfg)
    check_learning_rate(cfg)
    cfg = with_learnable_latency(cfg, HydraConfig.get().overrides.task)
    if cfg.trainer.get("max_epochs") == 0:
        log.warning("trainer.max_epochs=0: nothing is trained; the run validates%s the initial weights.",
                    " and tests" if cfg.get("test_after_fit", True) else "")
    checkpoint = load_checkpoint(cfg.ckpt_path) if cfg.ckpt_path else None  # a resume
    job = prepare(cfg, checkpoint, warm_start=True)
    if checkpoint is None:  # a resumed fit restores every tensor from its checkpoint
        check_frozen_parts_load(job.model, cfg.model.get("init_from"))
    earlier_metrics = _metrics_before_resume(job.run_dir, cfg.ckpt_path, checkpoint)
    job.trainer.callbacks.append(StoreOverrides(list(HydraConfig.get().overrides.task)))  # evaluating one recomposes it
    announce(job)
    trainer, model, datamodule = job.trainer, job.model, job.datamodule
    # Lightning loads checkpoints with tensors and plain data only, as latcoop.model.checkpoints does
    interruptible(trainer, trainer.fit, model, datamodule=datamodule, ckpt_path=cfg.ckpt_path, weights_only=True)
    metrics = _scalars(trainer.callback_metrics, ("val/",))
    if cfg.get("test_after_fit", True) and not trainer.fast_dev_run:
        best = _best_checkpoint(trainer)
        log.info("testing %s", best or "the weights as training left them (no checkpoint was saved)")
        tested = interruptible(trainer, trainer.test, model, datamodule=datamodule, ckpt_path=best, weights_only=True, verbose=not job.quiet)
        metrics.update(_scalars(_first(tested), ("test/",)))
    if trainer.is_global_zero and earlier_metrics:  # after fit and test: the CSV logger rewrites the file while it runs
        _merge_metrics(job.run_dir / "metrics.csv", earlier_metrics)
    return finish(job, metrics)


def evaluate(cfg: DictConfig) -> dict[str, Any]:
    """``latcoop validate|test|predict|stream``: a trained checkpoint (its own config recomposed) on one split."""
    task = cfg.task
    limit = f"limit_{'val' if task == 'validate' else task}_batches"
    if cfg.trainer.get(limit) in (0, 0.0):
        raise ConfigError(
            f"trainer.{limit}=0 {task}s no batch at all: pass a positive count (or a fraction of the split), "
            "or leave it out for the whole split."
        )
    if not cfg.ckpt_path and not cfg.get("untrained", False):
        raise ConfigError(
            f"latcoop {task} needs a trained model: pass ckpt_path=<run folder>/checkpoints/last.ckpt "
            "(not ckpt= or +ckpt_path=). To evaluate an untrained model on purpose, pass untrained=true."
        )
    checkpoint = load_checkpoint(cfg.ckpt_path) if cfg.ckpt_path else None
    if checkpoint is not None:
        cfg = with_checkpoint_config(cfg, checkpoint, cfg.ckpt_path, HydraConfig.get().overrides.task)
        with open_dict(cfg):
            cfg.ckpt_path = str(resolve(cfg.ckpt_path))  # zoo:<name> -> the shipped file, which Lightning reads too
    job = prepare(cfg, checkpoint, warm_start=checkpoint is None)
    announce(job)
    trainer, model, datamodule = job.trainer, job.model, job.datamodule
    args = dict(datamodule=datamodule, ckpt_path=cfg.ckpt_path, weights_only=True)
    metrics: dict[str, float] = {}
    if task == "stream":  # the test split in time order, one ego frame at a time (latcoop.run.stream)
        from latcoop.run.stream import play

        metrics = play(job, checkpoint)
    elif task == "predict":
        batches = interruptible(trainer, trainer.predict, model, **args)
        if trainer.is_global_zero:  # one record per ego frame, for pictures (latcoop show)
            write_predictions(job.run_dir, batches, describe(cfg), OmegaConf.to_container(cfg.channel, resolve=True))
    else:
        step, prefix = (trainer.validate, "val/") if task == "validate" else (trainer.test, "test/")
        metrics = _scalars(_first(interruptible(trainer, step, model, **args, verbose=not job.quiet)), (prefix,))
    return finish(job, metrics)


def interruptible(trainer: L.Trainer, call: Any, *args: Any, **kwargs: Any) -> Any:
    """``call(*args, **kwargs)``; Ctrl-C stays a KeyboardInterrupt (Lightning turns it into exit 1 with
    no word after its graceful shutdown), so the command line says so and exits 130."""
    try:
        return call(*args, **kwargs)
    except SystemExit:
        if trainer.interrupted:
            raise KeyboardInterrupt from None
        raise


def prepare(cfg: DictConfig, checkpoint: Optional[dict], warm_start: bool) -> Job:
    """Seed, write the run folder's config.yaml, and build the data module, the model (checked
    against ``checkpoint``'s tensors) and the trainer."""
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    if not isinstance(cfg.seed, int) or isinstance(cfg.seed, bool) or not 0 <= cfg.seed < 2**32:
        raise ConfigError(f"seed={cfg.seed!r}: it must be an integer in [0, 2**32), e.g. seed=1.")
    L.seed_everything(cfg.seed, workers=True, verbose=False)
    if cfg.deterministic:
        torch.use_deterministic_algorithms(True, warn_only=True)
    if rank_zero_only.rank == 0:  # under DDP every rank may run this job; one writes the folder
        atomic_write_text(run_dir / "config.yaml", OmegaConf.to_yaml(cfg, resolve=True))
    if checkpoint is not None:  # before anything is built
        _check_same_input(cfg, checkpoint)
    datamodule = build_datamodule(cfg)
    model = build_model(cfg, warm_start=warm_start)  # resuming needs init_lr_scale's groups
    if checkpoint is not None:
        check_fits(model, checkpoint["state_dict"], cfg.ckpt_path)
    quiet = not cfg.get("verbose", False)
    if quiet:
        _quiet_lightning()
    return Job(cfg, run_dir, datamodule, model, build_trainer(cfg), quiet)


def _check_same_input(cfg: DictConfig, checkpoint: dict) -> None:
    """DataError (one line) when the data's grid, which sets the encoder's input, is not the one the
    checkpoint was trained on: the usual cause of a checkpoint that does not fit, named as such."""
    theirs = stored_config(checkpoint, cfg.ckpt_path).get("data", {}).get("grid") or {}
    ours = OmegaConf.to_container(cfg.data.get("grid") or {}, resolve=True)
    differ = [k for k in ("z_cells", "range", "cell") if k in theirs and k in ours and theirs[k] != ours[k]]
    if differ:
        said = ", ".join(f"data.grid.{k}={ours[k]} (trained: {theirs[k]})" for k in differ)
        chosen = HydraConfig.get().runtime.choices.get("data") or cfg.data.name
        raise DataError(
            f"data={chosen} gives other grids than checkpoint {cfg.ckpt_path} was trained on: {said}. "
            "Evaluate it on data with the grid it was trained on, or train a model on this data."
        )


def announce(job: Job) -> None:
    """Check the launch and log the one line that says what runs where."""
    check_launch(job.trainer)
    trainable = sum(p.numel() for p in job.model.parameters() if p.requires_grad)
    total = sum(p.numel() for p in job.model.parameters())
    log.info("%s: %s | %s parameters (%s trainable) | run folder %s", job.cfg.task, describe(job.cfg),
             get_human_readable_count(total), get_human_readable_count(trainable), job.run_dir)
    job.start = time.perf_counter()


def finish(job: Job, metrics: dict[str, float]) -> dict[str, Any]:
    """The job's results: written to ``results.json`` (rank zero) and printed."""
    cfg = job.cfg
    results = {
        "task": cfg.task,
        "method": describe(cfg),
        "components": {g: cfg[g].get("name") for g in ("encoder", "compensator", "fuser", "head")},
        "metrics": metrics,
        "protocol": protocol(cfg, job.model),
        "speed": run_speed(job.trainer),
        "ckpt_path": cfg.ckpt_path,
        "wall_s": round(time.perf_counter() - job.start, 2),
        "machine": f"{platform.node()} {platform.processor() or platform.machine()}, torch {torch.__version__}",
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
    }
    if job.trainer.is_global_zero:
        atomic_write_text(job.run_dir / "results.json", json.dumps(results, indent=2))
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


def _best_checkpoint(trainer: L.Trainer) -> Optional[str]:
    return getattr(trainer.checkpoint_callback, "best_model_path", "") or None


def _first(results: list[dict]) -> dict:
    return results[0] if results else {}


def _scalars(metrics: Any, prefixes: tuple[str, ...]) -> dict[str, float]:
    return {k: float(v) for k, v in dict(metrics).items() if k.startswith(prefixes) and torch.as_tensor(v).numel() == 1}
