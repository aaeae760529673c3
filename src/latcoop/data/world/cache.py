"""The scene cache: one ``.npz`` file per scene, written once, verified on every load.

Layout: ``<root>/world-<key>/<split>-seed<split_seed>-<index>.npz`` where ``key`` hashes the
whole world config plus the file format version, so a changed config never reuses old files.
Root: the ``cache_dir`` setting, else the ``LATCOOP_CACHE`` environment variable, else
``~/.cache/latcoop``. Writes are atomic (a temporary file in the same folder, then
``os.replace``), so an interrupted run leaves no half-written scene. Every file carries its format
version, config key and a SHA-256 of its arrays; a file that fails any check is reported with a
warning and regenerated, never silently loaded.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import warnings
import zipfile
from pathlib import Path

import numpy as np

from latcoop.data.world.config import FORMAT_VERSION, WorldConfig
from latcoop.data.world.scene import generate_scene, scene_seed
from latcoop.errors import DataError
from latcoop.io import usual_mode

_META = ("__format__", "__key__", "__checksum__")
_IDENTITY = "__scene__"  # which scene a file holds ("<split>-seed<seed>-<index>"); files of older versions lack it
_NOT_SCENE = (*_META, _IDENTITY)  # what a file holds beside the scene


class CorruptSceneWarning(UserWarning):
    """A cached scene was unreadable or did not match; it is regenerated."""


def cache_root(cache_dir: str | os.PathLike | None = None) -> Path:
    """The cache root folder (created if needed); DataError naming the path if it cannot be used."""
    chosen = cache_dir or os.environ.get("LATCOOP_CACHE") or Path.home() / ".cache" / "latcoop"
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
    if path.exists():
        try:
            scene = read_scene(path, key, identity)
            return path, (scene if load else None), False
        except DataError as err:
            warnings.warn(f"{err} Regenerating it.", CorruptSceneWarning, stacklevel=2)
    scene = generate_scene(cfg, scene_seed(split_seed, index))
    save_scene(path, scene, key, identity)
    return path, scene, True
