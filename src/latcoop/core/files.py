"""Atomic file writes: a reader never sees a half-written file, an interrupted write leaves none."""

from __future__ import annotations

import os
import re
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any


def usual_mode(tmp: str | Path) -> None:
    """Give a temporary file the mode a plain ``open`` would (0666 less the umask): ``mkstemp``
    makes it 0600, which would hide results and shared caches from the other users of a machine."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)


def atomic_write(path: str | Path, write: Callable[[Path], None], suffix: str = ".tmp") -> Path:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then rename it onto ``path``
    (``suffix``: the temporary name's ending, for writers that choose a format by it)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        usual_mode(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically."""
    return atomic_write(path, lambda tmp: tmp.write_text(text))


def atomic_torch_save(path: str | Path, obj: Any) -> Path:
    """``torch.save`` to ``path`` atomically."""
    import torch  # here, so the scene cache's writers (numpy only) need not load torch

    return atomic_write(path, lambda tmp: torch.save(obj, tmp))


def save_figure(fig: Any, path: Path, rect: tuple[float, float, float, float] = (0, 0, 1, 1), dpi: int = 120) -> Path:
    """Lay out (within ``rect`` of the figure), write atomically as PNG and close a matplotlib figure."""
    import matplotlib.pyplot as plt

    fig.tight_layout(rect=rect)
    atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=dpi))
    plt.close(fig)
    return path


def portable(text: str, **places: str | Path) -> str:
    """``text`` with this machine's absolute paths written as placeholders, for pages that are
    committed and read elsewhere: each of ``places`` (name=folder) as ``<name>``, the working folder
    as ``.``, the home folder as ``~``."""
    table = {str(Path(folder).resolve()): f"<{name}>" for name, folder in places.items()}
    table.setdefault(str(Path.cwd()), ".")
    table.setdefault(str(Path.home()), "~")
    for prefix in sorted(table, key=len, reverse=True):  # the deepest first: runs/ inside the working folder
        text = re.sub(re.escape(prefix) + r"(?![\w.-])", lambda _m, p=prefix: table[p], text)
    return text


def writable_folder(folder: str | Path, key: str) -> Path:
    """``folder``, created if missing, once a file can be written in it; else one LatcoopError
    naming the option (``key``) and the reason, before any work starts."""
    from latcoop.core.errors import LatcoopError

    folder = Path(folder).expanduser()
    try:
        if folder.exists() and not folder.is_dir():
            raise NotADirectoryError(f"{folder} is a file")
        folder.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".latcoop-write-check.", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as err:
        raise LatcoopError(
            f"{key}={folder} cannot be written ({err.strerror or err}); name a folder you can write."
        ) from None
    return folder
