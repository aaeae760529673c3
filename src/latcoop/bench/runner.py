"""Runs a benchmark's steps: each one ``latcoop`` command in its own process, up to N side by side,
each once the trainings whose checkpoints it reads have finished; a step whose outputs exist is reused."""

from __future__ import annotations

import itertools
import json
import os
import shlex
import subprocess
import sys
import time
from collections.abc import Callable
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Optional

import yaml
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.override_parser.types import Override


def arg_value(args: list[str], key: str) -> str | None:
    """The value of ``key=...`` among a step's arguments (None: not given)."""
    return next((a.split("=", 1)[1] for a in args if a.startswith(f"{key}=")), None)


def finished(args: list[str]) -> bool:
    """A step whose outputs already exist, so that a rerun (after an interruption, or after deleting
    one sweep's folder to re-evaluate it) reuses it: a training (or single test) run folder with its results.json,
    or, for a sweep, one finished job per point of the sweep (see ``sweep_jobs``)."""
    if args[0] == "fit" or (args[0] in ("test", "stream") and "-m" not in args):  # one run in its own folder
        folder = arg_value(args, "hydra.run.dir")
        return folder is not None and (Path(folder) / "results.json").is_file()
    jobs = sweep_jobs(args)
    return jobs is not None and all(folder is not None for folder in jobs.values())


def sweep_jobs(args: list[str]) -> Optional[dict[frozenset[str], Optional[Path]]]:
    """Each point of a sweep step (its overrides, one value per swept key) and the job folder under
    its ``hydra.sweep.dir`` that finished it (None: not yet); None for a step that is not a sweep.

    A job folder counts only if its results.json exists and Hydra's record of its overrides
    (``.hydra/overrides.yaml``) equals the point's, so two sweeps that share a folder (one sweep
    split into two commands, e.g. the target latencies first) are told apart, and a job of an
    earlier command with other overrides is never taken for this one's.
    """
    folder = arg_value(args, "hydra.sweep.dir")
    if folder is None:
        return None
    points = [frozenset(point) for point in itertools.product(*(
        _job_overrides(override) for override in OverridesParser.create().parse_overrides(
            [a for a in args[1:] if "=" in a and not a.startswith(("hydra.", "task="))])
    ))]
    done: dict[frozenset[str], Path] = {}
    for results in sorted(Path(folder).glob("*/results.json")):
        record = results.parent / ".hydra" / "overrides.yaml"
        try:
            overrides = yaml.safe_load(record.read_text()) or []
        except (OSError, yaml.YAMLError):  # no record, or a damaged one: not a job to reuse
            continue
        done.setdefault(frozenset(o for o in overrides if not o.startswith("task=")), results.parent)
    return {point: done.get(point) for point in points}


def _job_overrides(override: Override) -> list[str]:
    """One override of a ``-m`` command as its jobs record it, one entry per swept value (written
    as Hydra's basic sweeper writes them: ``channel.tau=0,5`` -> ``channel.tau=0``, ``channel.tau=5``;
    ``encoder.widths=[8,16,32]`` is one value)."""
    key = override.get_key_element()
    if override.is_sweep_override():
        return [f"{key}={value}" for value in override.sweep_string_iterator()]
    return [f"{key}={override.get_value_element_as_str()}"]


def recorded_wall(args: list[str]) -> float:
    """Wall seconds a finished step took when it ran (from its results.json files; a sweep's jobs only)."""
    if args[0] in ("fit", "stream"):
        return json.loads((Path(arg_value(args, "hydra.run.dir")) / "results.json").read_text()).get("wall_s", 0.0)
    jobs = (sweep_jobs(args) or {}).values()
    return sum(json.loads((job / "results.json").read_text()).get("wall_s", 0.0) for job in jobs if job is not None)


def needs(args: list[str]) -> list[Path]:
    """The training run folders whose checkpoints a step reads (``model.init_from``, ``ckpt_path``, ``model.teacher``)."""
    return [Path(v).parents[1] for key in ("model.init_from", "ckpt_path", "model.teacher") if (v := arg_value(args, key))]


def ready(args: list[str]) -> bool:
    """Every training the step reads from has finished (its results.json exists; last.ckpt alone appears mid-run)."""
    return all((folder / "results.json").is_file() for folder in needs(args))


def start_step(name: str, args: list[str], logs: Path, threads: Optional[int]) -> tuple[subprocess.Popen, float]:
    """Start one latcoop command in a child process logging to ``<logs>/<name>.log``; returns it and its start time."""
    logs.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ)
    if threads:  # steps side by side (and a step's DDP processes) share the cores
        env.update(OMP_NUM_THREADS=str(threads), MKL_NUM_THREADS=str(threads))
    with (logs / f"{name}.log").open("w") as out:
        child = subprocess.Popen([sys.executable, "-m", "latcoop.cli.main", *args], stdout=out, stderr=subprocess.STDOUT, env=env)
    return child, time.perf_counter()


def step_threads(args: list[str], jobs: int) -> Optional[int]:
    """Threads of each process of a step (None: torch's default) when ``jobs`` steps share the cores
    and a ``trainer=ddp_cpu`` step's own processes (``trainer.devices``, 2 by default) share its part:
    more threads than cores slow every process down. An ``OMP_NUM_THREADS`` set by the caller wins."""
    processes = int(arg_value(args, "trainer.devices") or _ddp_cpu_devices()) if arg_value(args, "trainer") == "ddp_cpu" else 1
    if "OMP_NUM_THREADS" in os.environ or jobs * processes == 1:
        return None
    return max(1, (os.cpu_count() or 1) // (jobs * processes))


@cache
def _ddp_cpu_devices() -> int:
    """The processes ``trainer=ddp_cpu`` starts (``devices`` of the packaged conf/trainer/ddp_cpu.yaml)."""
    return int(yaml.safe_load((resources.files("latcoop.conf") / "trainer" / "ddp_cpu.yaml").read_text())["devices"])


def run_plan(make_plan: Callable[[], list[tuple[str, list[str]]]], logs: Path, jobs: int) -> tuple[dict[str, float], set[str]]:
    """Run every step of ``make_plan()`` not finished yet, up to ``jobs`` at a time, each once the trainings
    it reads from have finished. The plan is made again after every step (a preset's later steps may
    depend on earlier results). Returns the steps' wall times and the names of the reused ones.
    A failed step stops the benchmark (the others running are stopped too)."""
    walls: dict[str, float] = {}
    reused: set[str] = set()
    running: dict[str, tuple[subprocess.Popen, float]] = {}
    while True:
        plan = make_plan()
        for name, args in plan:
            if name not in walls and name not in running and finished(args):
                walls[name] = recorded_wall(args)
                reused.add(name)
                print(f"        {name}: reused, its outputs exist from an earlier invocation ({walls[name]:.0f} s then)", flush=True)
        waiting = [(n, a) for n, a in plan if n not in walls and n not in running]
        for name, args in [step for step in waiting if ready(step[1])][: jobs - len(running)]:
            print(f"[{len(walls) + len(running) + 1}/{len(plan)}] {name}: latcoop {shlex.join(args)}", flush=True)
            running[name] = start_step(name, args, logs, step_threads(args, jobs))
        if not running:
            if waiting:
                raise SystemExit(f"benchmark steps {', '.join(n for n, _ in waiting)} read checkpoints that no step makes "
                                 f"({', '.join(str(p) for _, a in waiting for p in needs(a))}).")
            return walls, reused
        # wait for a step to end; only then is the plan made (and every step's outputs looked up) again
        while (done := next((n for n, (child, _) in running.items() if child.poll() is not None), None)) is None:
            time.sleep(1.0)
        child, begin = running.pop(done)
        walls[done] = time.perf_counter() - begin
        if child.returncode != 0:
            for other, _ in running.values():
                other.terminate()
            log = logs / f"{done}.log"
            tail = "".join(log.read_text().splitlines(keepends=True)[-15:])
            raise SystemExit(f"benchmark step {done} failed (exit {child.returncode}); see {log}:\n{tail}")
        print(f"        {done}: done in {walls[done]:.0f} s", flush=True)
