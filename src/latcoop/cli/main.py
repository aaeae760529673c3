# Over 300 lines: the whole command line in one place (dispatch, the option and key checks that run
# before Hydra starts, the data subcommands); each part is short and they share the parsing.
"""The `latcoop` command line: plain Hydra underneath, so overrides and `-m` multiruns just work.

    latcoop fit compensator=syncnet fuser=disconet
    latcoop fit -m compensator=none,ve,syncnet          (-m may stand anywhere on the line)
    latcoop test ckpt_path=runs/fit/.../checkpoints/last.ckpt channel=fixed channel.tau=5
    latcoop validate ckpt_path=...                      (the validation split; same overrides as test)
    latcoop predict ckpt_path=...                       (detections of the test split -> predictions.pt)
    latcoop stream ckpt_path=... channel=gilbert_elliott (the test split played in time order: AP, ms per frame)
    latcoop show runs/predict/<a> [runs/predict/<b>]    (PNGs of frames, runs side by side: TP / FP / missed)
    latcoop test ... untrained=true                     (evaluate random weights on purpose)
    latcoop report runs/multirun/test/<date>            (AP table, CSV and plots of many runs; --help)
    latcoop config fuser=v2vnet                         (print the composed config)
    latcoop plugins                                      (every registered component)
    latcoop zoo                                          (the shipped checkpoints: ckpt_path=zoo:<name>)
    latcoop data generate data=default                  (fill the scene cache)
    latcoop data show data=tiny                         (a PNG of a scene)
    latcoop data stats data=default                     (how much latency can matter on a world)
    latcoop data check data=v2xsim data.root=...        (do real V2X-Sim files fit the adapter?)
    latcoop --version
"""

from __future__ import annotations

import difflib
import gc
import logging
import os
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Optional

from latcoop.core.console import console_handler
from latcoop.core.errors import LatcoopError
from latcoop.core.registry import unknown_choice_message

TASKS = ("fit", "validate", "test", "predict", "stream")
COMMANDS = (*TASKS, "config", "plugins", "zoo", "data", "report", "show")
MULTIRUN_FLAGS = ("-m", "--multirun")

log = logging.getLogger("latcoop")
# Errors raised inside Hydra's job function; Hydra itself would print a traceback hint and move on.
_failures: list[str] = []


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of the console script; returns the exit status (0 ok, 1 Hydra error, 2 user error)."""
    args = list(sys.argv[1:] if argv is None else argv)
    for variable in ("LATCOOP_RUNS", "LATCOOP_CACHE"):  # set but empty means unset, not the working folder
        if os.environ.get(variable) == "":
            del os.environ[variable]
    if not args or args[0] in ("-h", "--help", "help"):
        print(__doc__)
        return 0
    if args[0] in ("-V", "--version", "version"):
        import torch

        from latcoop import __version__

        print(f"latcoop {__version__} (torch {torch.__version__}, Python {sys.version.split()[0]})")
        return 0
    command, rest = args[0], args[1:]
    try:
        if command in TASKS:
            return run_hydra(command, rest)
        task = ddp_child_task(args)
        if task:  # Lightning's DDP re-runs `latcoop <overrides> task=<task>` once per extra GPU process
            return run_hydra(task, [a for a in args if not a.startswith("task=")])
        if command == "config":
            cfg = check_config(rest)
            if cfg is None or any(not ("=" in a or a.startswith("~")) for a in rest):  # Hydra's flags, or its own error
                return run_hydra("fit", ["--cfg", "job", *rest])
            from omegaconf import OmegaConf

            print(OmegaConf.to_yaml(cfg), end="")  # what `--cfg job` prints, composed once
            return 0
        if command == "plugins":
            from latcoop.cli.plugins_table import print_plugins

            print_plugins()
            return 0
        if command == "zoo":
            from latcoop.cli.zoo_table import print_zoo

            print_zoo()
            return 0
        if command == "data":
            return data_command(rest)
        if command == "report":
            from latcoop.reporting.report import report_main

            return report_main(rest)
        if command == "show":
            from latcoop.cli.show import show_main

            return show_main(rest)
        raise LatcoopError(unknown_choice_message("command", command, list(COMMANDS)))
    except LatcoopError as err:
        print_error(str(err))
        return 2
    except KeyboardInterrupt:
        print_error("interrupted (Ctrl-C); files written so far are complete (every write is atomic).")
        return 130


def print_error(message: str) -> None:
    """One clear paragraph on stderr."""
    print(f"latcoop: error: {message}", file=sys.stderr)


def config_groups() -> dict[str, list[str]]:
    """Every config group and its options, from latcoop's conf/ (and plugin config folders)."""
    from latcoop.core.searchpath import config_roots

    groups: dict[str, set[str]] = {}
    for root in config_roots():
        for folder in root.iterdir():
            if folder.is_dir() and not folder.name.startswith(("_", ".")):
                names = {Path(f.name).stem for f in folder.iterdir() if f.name.endswith(".yaml")}
                groups.setdefault(folder.name, set()).update(names)
    return {g: sorted(n) for g, n in groups.items()}


def _root_keys() -> set[str]:
    """The root config's own keys (seed, task, ckpt_path, ...): never misspelt groups."""
    from omegaconf import OmegaConf

    return set(OmegaConf.load(conf_root() / "config.yaml").keys()) | {"resume"}


def check_choices(overrides: list[str], keys: bool = False) -> None:
    """An unknown group option fails before Hydra starts, listing the options and the closest one;
    with ``keys``, so does a misspelt config key (see ``_check_keys``)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    try:
        parsed = OverridesParser.create().parse_overrides([o for o in overrides if not o.startswith("-")])
    except HydraException:
        return  # malformed overrides: Hydra reports them itself, clearly
    groups, roots = config_groups(), _root_keys()
    for override in parsed:
        group = override.key_or_group
        if "." not in group and group not in groups and group not in roots:
            # `compensater=x` makes Hydra advise `+compensater=x`, which would be silently ignored
            close = difflib.get_close_matches(group, list(groups), n=1, cutoff=0.75)
            if close:
                raise LatcoopError(
                    f"'{group}' is not a config group; did you mean {close[0]}= ? The groups: {', '.join(sorted(groups))}."
                )
        root = group.split(".", 1)[0].split("@", 1)[0]
        if (override.is_add() or override.is_force_add()) and root not in groups and root not in roots and root != "hydra":
            # `+chanel.tau=5` adds a node that no component, job or callback reads
            close = difflib.get_close_matches(root, [*groups, *roots], n=1, cutoff=0.6)
            raise LatcoopError(
                f"{override.input_line} adds '{root}', which nothing reads: it is neither a config group nor a root key"
                + (f"; did you mean {close[0]}{group[len(root):]}= (without the +)?" if close else ".")
            )
        if group not in groups or override.is_delete():
            continue
        value = override.value()
        choices = list(getattr(value, "list", [value]))
        for choice in choices:
            if isinstance(choice, str) and choice not in groups[group] and choice != "null":
                raise LatcoopError(unknown_choice_message(f"{group} option", choice, groups[group]))
    if keys:
        _check_keys(parsed, groups, roots)


def _check_keys(parsed: list, groups: dict[str, list[str]], roots: set[str]) -> None:
    """A misspelt config key (`trainer.max_epoch=1`, `ckpt=x`) fails naming the closest key: Hydra
    would advise `+key=...`, which adds a key that nothing reads. Composes the config once (with
    the command's group choices, the first of a sweep: presets may add keys), only when a plain key
    is overridden."""
    from hydra import compose, initialize_config_module
    from hydra.errors import HydraException
    from omegaconf import OmegaConf

    from latcoop.core.searchpath import register_search_path

    def adds_or_deletes(o) -> bool:
        return o.is_add() or o.is_force_add() or o.is_delete()

    plain_keys = [
        o for o in parsed
        if not adds_or_deletes(o) and not o.key_or_group.startswith("hydra") and "@" not in o.key_or_group
        and o.key_or_group not in groups and ("." in o.key_or_group or o.key_or_group not in roots)
    ]
    if not plain_keys:
        return
    choices = [
        f"{o.key_or_group}={getattr(o.value(), 'list', [o.value()])[0]}"
        for o in parsed if o.key_or_group in groups and not adds_or_deletes(o)
    ]
    register_search_path()
    try:
        with initialize_config_module("latcoop.conf", version_base="1.3"):
            cfg = compose("config", overrides=choices)
    except HydraException:
        return  # Hydra reports a broken composition itself
    for o in plain_keys:
        key = o.key_or_group
        parent, _, leaf = key.rpartition(".")
        node = OmegaConf.select(cfg, parent) if parent else cfg
        if node is None or not OmegaConf.is_dict(node) or leaf in node:
            continue
        _check_trained_key(o, parsed, choices, groups)
        close = difflib.get_close_matches(leaf, [str(k) for k in node.keys()], n=1, cutoff=0.6)
        hint = f"; did you mean {parent + '.' if parent else ''}{close[0]}=" if close else ""
        owners = _options_with_key(parent, leaf, groups) if "." not in parent else []
        if owners:  # `channel.tau=5` while the channel is exponential: the key of another option
            raise LatcoopError(
                f"'{key}' is not a key of the {parent} this command composes ({parent}={node.get('name', '?')}); it belongs "
                f"to {', '.join(f'{parent}={o}' for o in owners)}: add {parent}={owners[0]} to the command."
            )
        raise LatcoopError(
            f"'{key}' is not a config key{hint}? `latcoop config` prints every key (a '+' would add a key "
            "that nothing reads)."
        )


def _options_with_key(group: str, key: str, groups: dict[str, list[str]]) -> list[str]:
    """The options of config group ``group`` whose YAML states ``key`` (and so take it)."""
    from latcoop.core.presets import preset

    found = []
    for option in groups.get(group, []):
        try:
            if key in preset(group, option):
                found.append(option)
        except Exception:  # a preset that needs the full config to load is not a candidate
            continue
    return found


def _check_trained_key(override, parsed: list, choices: list[str], groups: dict[str, list[str]]) -> None:
    """Evaluating a checkpoint, a key of a component the fit command line chose (``compensator.
    fuse_attention`` of a FASE run) is not in the default component this command line composes, so
    Hydra would refuse it: say how to set it instead."""
    from hydra import compose, initialize_config_module
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException
    from omegaconf import OmegaConf

    from latcoop.model.checkpoints import load_checkpoint, stored_overrides

    path = next((str(o.value()) for o in parsed if o.key_or_group == "ckpt_path" and o.value()), None)
    try:
        stored = OverridesParser.create().parse_overrides(stored_overrides(load_checkpoint(path)) or []) if path else []
    except Exception:  # no readable checkpoint: the task itself says what is wrong with it
        return
    chosen = {c.partition("=")[0] for c in choices}
    trained = [f"{o.key_or_group}={o.value()}" for o in stored if o.key_or_group in groups and not o.is_add()
               and not o.is_delete() and o.key_or_group not in chosen]
    try:
        with initialize_config_module("latcoop.conf", version_base="1.3"):
            cfg = compose("config", overrides=trained + choices)
    except HydraException:
        return  # a stored line that no longer composes: the task logs that itself
    key = override.key_or_group
    if not trained or OmegaConf.select(cfg, key, default="<absent>") == "<absent>":
        return
    group = key.partition(".")[0]
    name = OmegaConf.select(cfg, f"{group}.name", default=None)
    restate = [o.input_line for o in stored if o.key_or_group.startswith(f"{group}.") and o.key_or_group != key]
    raise LatcoopError(
        f"'{key}' is a key of the checkpoint's {group}" + (f" ({name})" if name else "") + ", which this command line "
        f"does not choose, so it cannot be set alone. Name the group as well: {group}={name or '<its option>'} "
        f"{override.input_line}" + (f" {' '.join(restate)}" if restate else "") + " (naming a group re-composes it from "
        "its preset, so the keys the fit command line set in it must be restated, as here)."
    )


def check_config(overrides: list[str]) -> Any:
    """`latcoop config` makes the checks `fit` makes before it prints: misspelt groups and keys,
    and every value the composed config holds (latcoop.run.validate). Returns the composed config
    (None where Hydra cannot compose it: its own message then says why)."""
    from hydra.errors import HydraException

    from latcoop.run.compose import compose_config
    from latcoop.run.validate import validate_config

    check_choices(overrides, keys=True)
    try:
        cfg = compose_config(overrides)
    except HydraException:
        return None
    validate_config(cfg)
    return cfg


def run_hydra(task: str, rest: list[str]) -> int:
    """Run a Hydra job (or multirun) of ``task`` with the given overrides."""
    import hydra

    from latcoop.core.searchpath import register_search_path
    from latcoop.run.launch import check_launcher, resume_overrides, run_dir_overrides

    multirun = any(a in MULTIRUN_FLAGS for a in rest)
    overrides = [a for a in rest if a not in MULTIRUN_FLAGS]
    check_choices([o for o in overrides if "=" in o or o.startswith("~")], keys=True)  # not --cfg's value
    check_launcher(overrides, multirun)
    overrides = resume_overrides(task, overrides, multirun)
    created = None
    if not any(a.startswith("-") for a in overrides):  # --cfg, --help, --info: no job runs, no folder
        overrides, created = run_dir_overrides(task, overrides, multirun)
    register_search_path()
    # conf/hydra/launcher/<plugin's name>.yaml are complete presets; Hydra warns that it also matches
    # them against the plugin's schema of the same name, which is what we want.
    warnings.filterwarnings("ignore", message=".*validated against ConfigStore schema with the same name")
    # Hydra 1.3 rejects overrides after -m: it always goes first.
    hydra_args = (["--multirun"] if multirun else []) + overrides + [f"task={task}"]

    @hydra.main(version_base="1.3", config_path="pkg://latcoop.conf", config_name="config")
    def job(cfg) -> None:
        from latcoop.run.tasks import run

        try:
            run(cfg)
        except LatcoopError as err:
            _failures.append(str(err))
            print_error(str(err))
            from hydra.core.hydra_config import HydraConfig

            # a failed point of a multirun leaves no half-written folder beside the good ones
            _discard_unfinished(Path(HydraConfig.get().runtime.output_dir))
        finally:
            # A job's model, trainer and data module hold each other in reference cycles, which
            # Python's collector frees only when it next runs a full pass: in a multirun every
            # finished job's tensors would stay (100-400 MB per test job on the default world).
            gc.collect()

    _failures.clear()
    saved = sys.argv
    # argv[0] stays the real program: Lightning's DDP re-runs sys.argv for its extra processes.
    sys.argv = [saved[0] if saved else "latcoop", *hydra_args]
    code = 1
    try:
        job()
        code = 2 if _failures else 0
    except SystemExit as exit_:
        code = exit_.code if isinstance(exit_.code, int) else 1
    finally:
        sys.argv = saved
        if created is not None and (code != 0 or not any(created.iterdir())):
            _discard_unfinished(created)
    return code


# What a run folder holds once a run has produced something worth keeping (or resuming).
_PRODUCTS = ("results.json", "checkpoints", "metrics.csv", "predictions.pt")


def _discard_unfinished(folder: Path) -> None:
    """A run that failed before producing anything leaves no folder that looks like a run (only
    Hydra's config and a log would be there); a folder holding results or checkpoints is kept."""
    import shutil

    if folder.is_dir() and not any(next(folder.rglob(name), None) for name in _PRODUCTS):
        shutil.rmtree(folder, ignore_errors=True)


def ddp_child_task(args: list[str]) -> Optional[str]:
    """The task of a command line that starts with overrides and names ``task=...`` (a DDP child)."""
    if not args or not ("=" in args[0] or args[0] in MULTIRUN_FLAGS):
        return None
    tasks = [a.split("=", 1)[1] for a in args if a.startswith("task=")]
    return tasks[-1] if tasks and tasks[-1] in TASKS else None


def data_command(rest: list[str]) -> int:
    """`latcoop data generate|show|stats|check [overrides]` on the composed data config."""
    if not rest or rest[0] not in ("generate", "show", "stats", "check"):
        raise LatcoopError(
            "Usage: latcoop data generate|show|stats|check [overrides...] (e.g. latcoop data generate data=default; "
            "latcoop data check data=v2xsim data.root=/path/to/V2X-Sim-det [split=train] [scene=0] [out=check.png])."
        )
    from hydra import compose, initialize_config_module
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from latcoop.core.searchpath import register_search_path

    action, overrides = rest[0], rest[1:]
    keys = ("out=", "split=", "scene=") if action == "check" else ("out=",)
    options = dict(o.split("=", 1) for o in overrides if o.startswith(keys))
    overrides = [o for o in overrides if not o.startswith(keys)]
    check_choices(overrides)
    register_search_path()
    try:
        with initialize_config_module("latcoop.conf", version_base="1.3"):
            cfg = compose("config", overrides=overrides)
    except (HydraException, OmegaConfBaseException) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise LatcoopError(f"{first} Check the override's spelling (`latcoop config` prints every key).") from None
    # outside a Hydra job nothing would print latcoop's progress lines: a console handler for this
    # command, and only it (a root handler an earlier job in this process left would print them twice)
    handler, level, propagate = console_handler(), log.level, log.propagate
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    log.propagate = False
    try:
        return _data_action(action, cfg, options)
    except OSError as err:
        raise LatcoopError(f"latcoop data {action} could not write or read '{err.filename}': {err.strerror}.") from None
    finally:
        log.removeHandler(handler)
        log.setLevel(level)
        log.propagate = propagate


def _data_action(action: str, cfg, options: dict) -> int:
    from latcoop.cli import data_commands
    if action == "generate":
        files = data_commands.generate(cfg.data)
        print(f"{len(files)} scene files ready in the cache.")
    elif action == "show":
        print(f"wrote {data_commands.show(cfg.data, Path(options.get('out', 'scene.png')))}")
    elif action == "check":
        from latcoop.data.v2xsim.check import check

        scene = options.get("scene")
        if scene is not None and not scene.lstrip("-").isdigit():
            raise LatcoopError(f"scene={scene}: give a scene id (an integer), e.g. scene=0.")
        result = check(cfg.data, Path(options.get("out", "v2xsim_check.png")), options.get("split", "train"), None if scene is None else int(scene))
        print("\n".join(result.lines()))
    else:
        from latcoop.bench.world_stats import print_stats

        print_stats(cfg.data)
    return 0


def conf_root() -> Path:
    """latcoop's own config folder (inside the installed package)."""
    from latcoop.core.searchpath import conf_root as root  # hydra: imported only when a command needs it

    return root()


if __name__ == "__main__":
    sys.exit(main())
