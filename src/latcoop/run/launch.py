"""Launch-time checks of the CLI: Hydra launcher plugins that must be installed, and `resume=`."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from typing import Optional

from latcoop.core.errors import LatcoopError

# hydra/launcher option -> (plugin module, its PyPI package, the latcoop extra that installs it)
LAUNCHER_EXTRAS = {
    "joblib": ("hydra_plugins.hydra_joblib_launcher", "hydra-joblib-launcher", "joblib"),
    "submitit_slurm": ("hydra_plugins.hydra_submitit_launcher", "hydra-submitit-launcher", "slurm"),
    "submitit_local": ("hydra_plugins.hydra_submitit_launcher", "hydra-submitit-launcher", "slurm"),
    "ray": ("hydra_plugins.hydra_ray_launcher", "hydra-ray-launcher", "ray"),
    "ray_aws": ("hydra_plugins.hydra_ray_launcher", "hydra-ray-launcher", "ray"),
}


def check_launcher(overrides: list[str], multirun: bool) -> None:
    """A launcher whose Hydra plugin is not installed fails here, naming the extra to install
    (Hydra itself only prints a traceback ending in "Unknown plugin class")."""
    import importlib.util

    for override in overrides:
        key, _, value = override.partition("=")
        if key.lstrip("+~") != "hydra/launcher" or value not in LAUNCHER_EXTRAS:
            continue
        module, package, extra = LAUNCHER_EXTRAS[value]
        try:
            found = importlib.util.find_spec(module) is not None
        except ImportError:
            found = False
        if not found:
            raise LatcoopError(
                f"hydra/launcher={value} needs the Hydra plugin {package}, which is not installed. Install it "
                f"with `pip install 'latcoop[{extra}]'` (from a clone: `.venv/bin/pip install -e '.[{extra}]'`; or "
                f"`pip install {package}`), or drop hydra/launcher "
                "to run the sweep points one after another."
            )
        if not multirun:
            print(f"latcoop: note: hydra/launcher={value} only takes effect in a multirun; add -m to sweep.", file=sys.stderr)


def resume_overrides(task: str, overrides: list[str], multirun: bool) -> list[str]:
    """Turn ``resume=true|<run folder>`` (also ``+resume=...`` and ``ckpt_path=last``) into overrides that
    continue that run in its own folder: ``hydra.run.dir=<folder>`` and its ``checkpoints/last.ckpt``.

    ``resume=true`` (or ``ckpt_path=last``) picks, among the fit runs under ``runs_dir`` started
    with the same options (so never a quick ``trainer=debug`` check of another command), the one
    whose last.ckpt is newest; ``resume=false`` (or no resume) changes nothing.
    """
    kept, wanted = [], None
    for override in overrides:
        key, _, value = override.partition("=")
        if key.lstrip("+") == "resume":
            wanted = value
        elif key == "ckpt_path" and value == "last":
            wanted = "true"
        else:
            kept.append(override)
    if wanted is None or wanted.lower() in ("false", "null", "none", ""):
        return kept
    if task != "fit" or multirun:
        raise LatcoopError(
            "resume continues one `latcoop fit` run in its own folder (no -m). To evaluate a checkpoint "
            "use ckpt_path=<run folder>/checkpoints/last.ckpt."
        )
    folder = _latest_run(kept) if wanted.lower() == "true" else Path(wanted).expanduser()
    last = folder / "checkpoints" / "last.ckpt"
    if not last.is_file():
        raise LatcoopError(
            f"resume={wanted}: {last} does not exist. Pass resume=<run folder> of a `latcoop fit` run that "
            "saved a checkpoint (callbacks.model_checkpoint with save_last: true; set "
            "+callbacks.model_checkpoint.every_n_train_steps=N to checkpoint inside epochs)."
        )
    folder = folder.resolve()
    if (folder / "results.json").is_file():
        raise LatcoopError(
            f"resume={wanted}: {folder} is a finished run (its results.json exists); resuming would rewrite it. "
            f"To train on from it, start a new run with model.init_from={folder / 'checkpoints' / 'last.ckpt'}."
        )
    check_resume_overrides(folder, kept, wanted)
    # before Hydra configures logging, so straight to the console
    print(f"latcoop: resuming {folder} from {last}", file=sys.stderr)
    return [*kept, f"hydra.run.dir={_quoted(str(folder))}", f"ckpt_path={_quoted(str(folder / 'checkpoints' / 'last.ckpt'))}"]


# What a resumed run may change: how long and how it trains and logs, not what it trains.
RESUMABLE_ROOTS = ("trainer", "callbacks", "logger", "hydra", "verbose", "runs_dir", "test_after_fit")


def check_resume_overrides(folder: Path, overrides: list[str], wanted: str) -> None:
    """A resumed run restores its model, optimiser and data order from its checkpoint: an override of
    anything else than RESUMABLE_ROOTS that the run was not started with would be recorded in its
    config but not applied, so it is refused in one line."""
    import yaml

    stored_file = folder / ".hydra" / "overrides.yaml"
    stored = yaml.safe_load(stored_file.read_text()) if stored_file.is_file() else None
    if not isinstance(stored, list):
        return  # a run folder of an older latcoop, or not Hydra's: nothing to compare with
    changed = [o for o in overrides if o not in stored and o.split("=", 1)[0].lstrip("+~").split(".")[0].split("/")[0] not in RESUMABLE_ROOTS]
    if changed:
        raise LatcoopError(
            f"resume={wanted}: {' '.join(changed)} would not apply to the resumed run, which continues as it was started "
            f"({' '.join(stored) or 'no overrides'}); only trainer, callbacks and logger settings may change. Drop them, "
            f"or start a new run from its weights with model.init_from={folder / 'checkpoints' / 'last.ckpt'}."
        )


def _runs_dir(overrides: list[str]) -> str:
    """``runs_dir`` as the run will see it: the override, else $LATCOOP_RUNS, else runs."""
    runs_dir = os.environ.get("LATCOOP_RUNS", "runs")
    for override in overrides:
        key, _, value = override.partition("=")
        if key == "runs_dir":
            runs_dir = value
    return runs_dir


def unique_run_dir(base: Path) -> Path:
    """Create and return ``base``, or ``base-2``, ``base-3``, ... when it exists: an exclusive
    create, so two runs started in the same second (or instant) never share a folder."""
    try:
        base.parent.mkdir(parents=True, exist_ok=True)
        for number in range(1, 10_000):
            folder = base if number == 1 else base.with_name(f"{base.name}-{number}")
            try:
                folder.mkdir()
                return folder
            except FileExistsError:
                continue
    except OSError as err:
        raise LatcoopError(
            f"The run folder {base} cannot be created ({err.strerror or err}). Set LATCOOP_RUNS (or runs_dir=) "
            "to a folder you can write, or pass hydra.run.dir=<folder>."
        ) from None
    raise LatcoopError(f"No free run folder next to {base}; pass hydra.run.dir=<folder>.")


def run_dir_overrides(task: str, overrides: list[str], multirun: bool) -> tuple[list[str], Optional[Path]]:
    """Overrides with the run (or sweep) folder made unique up front, unless the user named one;
    returns them and the folder created (None when the user named it)."""
    key = "hydra.sweep.dir" if multirun else "hydra.run.dir"
    named = [o.split("=", 1)[1].strip("'\"") for o in overrides if o.split("=", 1)[0].lstrip("+") == key]
    if named:
        if not multirun:
            check_unused_run_dir(Path(named[-1]).expanduser())
        return overrides, None
    if _configured_dir(overrides, key):
        return overrides, None
    stamp = time.strftime("%Y-%m-%d_%H-%M-%S")
    parts = ("multirun", task) if multirun else (task,)
    folder = unique_run_dir(Path(_runs_dir(overrides)).joinpath(*parts, stamp))
    return [*overrides, f"{key}={_quoted(str(folder))}"], folder


def check_unused_run_dir(folder: Path) -> None:
    """A run folder named by hand must not hold a finished run, whose results, config and
    checkpoints a second run would replace or mix with its own (a resumed run has no results yet)."""
    if (folder / "results.json").is_file():
        raise LatcoopError(
            f"hydra.run.dir={folder} holds a finished run (results.json); a second run there would mix with it. "
            "Name a new folder, or leave hydra.run.dir out for a dated one under runs_dir."
        )


def _configured_dir(overrides: list[str], key: str) -> bool:
    """Whether the composed config sets its own ``key`` (an experiment preset's folder, e.g.
    ``experiment=demo``) instead of the root config's dated default."""
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    from latcoop.core.searchpath import conf_root, register_search_path

    register_search_path()
    root = OmegaConf.load(conf_root() / "config.yaml")
    default = OmegaConf.to_container(root.hydra, resolve=False)[key.split(".")[1]]["dir"]
    GlobalHydra.instance().clear()
    try:
        with initialize_config_module("latcoop.conf", version_base="1.3"):
            cfg = compose("config", overrides=[o for o in overrides if not o.startswith("hydra/")], return_hydra_config=True)
    except Exception:  # a bad override: Hydra reports it itself when the run starts
        return False
    finally:
        GlobalHydra.instance().clear()
    section = OmegaConf.to_container(cfg.hydra, resolve=False)[key.split(".")[1]]
    return section.get("dir") != default


def _latest_run(overrides: list[str]) -> Path:
    """The fit run folder (under runs_dir) whose checkpoints/last.ckpt was written last."""
    runs_dir = _runs_dir(overrides)
    found = sorted(Path(runs_dir).glob("fit/*/checkpoints/last.ckpt"), key=lambda p: p.stat().st_mtime)
    wanted = _command(overrides)
    candidates = [p for p in found if _stored_command(p.parent.parent) == wanted]
    if not candidates:
        others = f" ({len(found)} other fit runs have a checkpoint, started with other options)" if found else ""
        raise LatcoopError(
            f"resume=true found no fit run under {Path(runs_dir) / 'fit'} started with these options "
            f"({' '.join(wanted) or 'none'}) that saved checkpoints/last.ckpt{others}; pass resume=<run folder> "
            "to continue a particular run."
        )
    return candidates[-1].parent.parent


# Overrides that name where a run goes, not what it computes.
_PLACE_KEYS = ("task", "hydra.run.dir", "ckpt_path", "runs_dir", "resume")


def _command(overrides: list[str]) -> list[str]:
    """The overrides that define what a run computes, sorted."""
    return sorted(o for o in overrides if o.split("=", 1)[0].lstrip("+") not in _PLACE_KEYS)


def _stored_command(folder: Path) -> Optional[list[str]]:
    """The command of a finished or killed run, from Hydra's record of its overrides."""
    import yaml

    try:
        stored = yaml.safe_load((folder / ".hydra" / "overrides.yaml").read_text()) or []
    except (OSError, yaml.YAMLError):
        return None
    return _command([str(o) for o in stored])


def _quoted(value: str) -> str:
    """A Hydra override value quoted, so folder names with '=' or ',' (multirun points) stay one string."""
    quote = "'" if "'" not in value else '"'
    return f"{quote}{value}{quote}"
