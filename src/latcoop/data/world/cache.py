"""The scene cache: one ``.npz`` file per scene, written once, verified on every load.

Layout: ``<root>/world-<key>/<split>-seed<split_seed>-<index>.npz`` where ``key`` hashes the
whole world config plus the file format version, so a changed config never reuses old files.
Root: the ``cache_dir`` setting, else the ``LATCOOP_CACHE`` environment variable, else
``~/.cache/latcoop``. Writes are atomic (a temporary file in the same folder, then
``os.replace``), so an interrupted run leaves no half-written scene (and processes generating
scenes side by side never see each other's half-written files). Every file carries its format
version, config key and a SHA-256 of its arrays; a file that fails any check is reported with a
warning and regenerated, never silently loaded.
"""

from __future__ import annotations

import hashlib
import multiprocessing
import os
import tempfile
import time
import warnings
import zipfile
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from latcoop.core.errors import DataError
from latcoop.core.files import usual_mode
from latcoop.data.progress import progress
from latcoop.data.world.config import FORMAT_VERSION, WorldConfig
from latcoop.data.world.scene import generate_scene, scene_seed

_META = ("__format__", "__key__", "__checksum__")
_IDENTITY = "__scene__"  # which scene a file holds ("<split>-seed<seed>-<index>"); files of older versions lack it
_NOT_SCENE = (*_META, _IDENTITY)  # what a file holds beside the scene


class CorruptSceneWarning(UserWarning):
    """A cached scene was unreadable or did not match; it is regenerated."""


def cache_root(cache_dir: str | os.PathLike | None = None) -> Path:
    """The cache root folder (created if needed); DataError naming the path if it cannot be used."""
    chosen = cache_dir or os.environ.get("LATCOOP_CACHE")
    if not chosen:
        if not os.environ.get("HOME"):  # Path.home() would fall back to the password file, or to '/'
            raise DataError(
                "HOME is not set, so the scene cache has no ~/.cache/latcoop: set LATCOOP_CACHE (or "
                "data.cache_dir) to a writable folder."
            )
        chosen = Path.home() / ".cache" / "latcoop"
    root = Path(os.path.expanduser(str(chosen)))
    try:
        root.mkdir(parents=True, exist_ok=True)
        probe = tempfile.NamedTemporaryFile(dir=root, prefix=".probe-", delete=True)
        probe.close()
    except OSError as err:
        raise DataError(
            f"The scene cache folder '{root}' cannot be created or written ({err.strerror or err}). "
            "Set data.cache_dir (or the LATCOOP_CACHE environment variable) to a writable folder."
        ) from err
    return root


def scene_path(root: Path, cfg: WorldConfig, split: str, split_seed: int, index: int) -> Path:
    return root / f"world-{cfg.key()}" / f"{split}-seed{int(split_seed)}-{int(index):04d}.npz"


def checksum(arrays: dict[str, np.ndarray]) -> str:
    """SHA-256 over every array's name, dtype, shape and bytes (in name order)."""
    digest = hashlib.sha256()
    for name in sorted(arrays):
        if name in _NOT_SCENE:
            continue
        value = np.ascontiguousarray(arrays[name])
        digest.update(f"{name}|{value.dtype.str}|{value.shape}|".encode())
        digest.update(value.tobytes())
    return digest.hexdigest()


def save_scene(path: Path, scene: dict[str, np.ndarray], key: str, identity: str | None = None) -> None:
    """Write ``scene`` atomically with its format version, config key, checksum and (for the
    synthetic world) the identity of the scene, so a file copied over another scene's is caught."""
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = dict(scene)
    if identity is not None:
        payload[_IDENTITY] = np.array(identity)
    payload["__format__"] = np.array(FORMAT_VERSION)
    payload["__key__"] = np.array(key)
    payload["__checksum__"] = np.array(checksum(scene))
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}-", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            np.savez_compressed(handle, **payload)
            handle.flush()
            os.fsync(handle.fileno())
        usual_mode(tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def read_scene(path: Path, key: str, identity: str | None = None) -> dict[str, np.ndarray]:
    """Load and verify a scene file; DataError saying what is wrong if any check fails."""
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as err:
        raise DataError(f"Scene file '{path}' is unreadable ({type(err).__name__}: {err}).") from err
    missing = [m for m in _META if m not in arrays]
    if missing:
        raise DataError(f"Scene file '{path}' lacks {', '.join(missing)}: not a latcoop scene of this version.")
    version = int(arrays["__format__"])
    if version != FORMAT_VERSION:
        raise DataError(f"Scene file '{path}' has format version {version}, this latcoop writes {FORMAT_VERSION}.")
    if str(arrays["__key__"]) != key:
        raise DataError(f"Scene file '{path}' was made from another world config (key {arrays['__key__']}, expected {key}).")
    if str(arrays["__checksum__"]) != checksum(arrays):
        raise DataError(f"Scene file '{path}' fails its checksum (corrupt or truncated).")
    if identity is not None and _IDENTITY in arrays and str(arrays[_IDENTITY]) != identity:
        raise DataError(f"Scene file '{path}' holds scene {arrays[_IDENTITY]}, not {identity} (a file copied over another).")
    return {k: v for k, v in arrays.items() if k not in _NOT_SCENE}


def ensure_scene(
    cfg: WorldConfig, root: Path, split: str, split_seed: int, index: int, load: bool = True
) -> tuple[Path, dict[str, np.ndarray] | None, bool]:
    """Make sure scene ``index`` of ``split`` is cached; returns (path, scene or None, generated?).

    A file that fails verification is reported with a CorruptSceneWarning and regenerated. With
    ``load=False`` an existing valid file is only verified, and None is returned for it.
    """
    path = scene_path(root, cfg, split, split_seed, index)
    key, identity = cfg.key(), path.stem
    if path.is_dir():  # no scene can be written there: regenerating would fail after the work
        raise DataError(
            f"The scene cache path '{path}' is a folder, not a scene file: remove it (the scene is then "
            "generated again) or set data.cache_dir to another folder."
        )
    if path.exists():
        try:
            scene = read_scene(path, key, identity)
            return path, (scene if load else None), False
        except DataError as err:
            warnings.warn(f"{err} Regenerating it.", CorruptSceneWarning, stacklevel=2)
    scene = generate_scene(cfg, scene_seed(split_seed, index))
    save_scene(path, scene, key, identity)
    return path, scene, True


# A missing scene that took longer than this to generate makes ``ensure_scenes`` generate the rest
# on every core: worth a process start-up (about half a second) for the default world's scenes
# (about 2 s each on one core), not for the tiny world's (a tenth of that).
PARALLEL_AFTER_S = 0.5


@contextmanager
def _environment(**values: str) -> Iterator[None]:
    """Set environment variables for the processes started inside the block, then restore them."""
    saved = {key: os.environ.get(key) for key in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


def _generate(cfg: WorldConfig, root: Path, job: tuple[str, int, int]) -> Path:
    return ensure_scene(cfg, root, *job, load=False)[0]


def ensure_scenes(
    cfg: WorldConfig,
    root: Path,
    jobs: Sequence[tuple[str, int, int]],
    description: str = "scenes",
) -> list[Path]:
    """``ensure_scene`` (without loading) for each ``(split, split_seed, index)``; returns the paths.

    Existing files are verified here; missing ones are generated, on every core once one of them
    has shown itself slow (``PARALLEL_AFTER_S``). Scenes are deterministic functions of (config,
    seed), so the files do not depend on how many processes made them. Progress is shown under
    ``description``.
    """
    jobs = list(jobs)
    missing = [job for job in jobs if not scene_path(root, cfg, *job).exists()]
    present = [job for job in jobs if job not in missing]  # a handful of jobs: a list is fine
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    workers = min(len(missing) - 1, cores)

    def run() -> Iterator[Path]:
        for job in present:
            yield _generate(cfg, root, job)  # verify (and regenerate a corrupt one)
        if not missing:
            return
        start = time.perf_counter()
        yield _generate(cfg, root, missing[0])
        rest = missing[1:]
        if workers < 2 or time.perf_counter() - start < PARALLEL_AFTER_S:
            yield from (_generate(cfg, root, job) for job in rest)
            return
        # spawn, not fork: the parent may hold torch's threads; the workers need numpy only, one
        # thread each (the cores are the workers'), which they read from the environment at start
        with _environment(OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1"), ProcessPoolExecutor(
            workers, mp_context=multiprocessing.get_context("spawn")
        ) as pool:
            yield from pool.map(_generate, [cfg] * len(rest), [root] * len(rest), rest)

    for _ in progress(run(), description, total=len(jobs)):
        pass
    return [scene_path(root, cfg, *job) for job in jobs]
