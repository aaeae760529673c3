"""Where the files of a V2X-Sim scene lie: ``<root>/<split_dir>/agent<a>/<scene>_<frame>/0.npy``.

Frame numbers come from the folder names, so a keyframe the preprocessing skipped (the release
writes nothing for a keyframe without a car in range) is a gap in time, never bridged. A vehicle
in the scene whose every keyframe was skipped has no folder of that scene at all: it is absent.
"""

from __future__ import annotations

import re
from pathlib import Path

from latcoop.core.errors import DataError

_FOLDER = re.compile(r"^(\d+)_(\d+)$")
FILE_NAME = "0.npy"


def agent_dir(root: Path, split_dir: str, agent: int) -> Path:
    return root / split_dir / f"agent{agent}"


def check_root(root: str | Path | None) -> Path:
    """The data root as a Path; DataError naming it if it is not a folder."""
    if root is None or str(root) in ("", "???"):
        raise DataError(
            "data.root is not set: give the folder of the preprocessed V2X-Sim detection data, e.g. "
            "`latcoop fit experiment=paper_v2xsim data.root=/path/to/V2X-Sim-det` (see docs/datasets.md)."
        )
    path = Path(str(root)).expanduser()
    if not path.is_dir():
        raise DataError(
            f"data.root '{path}' does not exist or is not a folder. Expected the preprocessed V2X-Sim detection "
            "data: <root>/<split>/agent<a>/<scene>_<frame>/0.npy (see docs/datasets.md)."
        )
    return path


def scene_files(root: Path, split_dir: str, agents: int, scene: int) -> list[dict[int, Path]]:
    """For each agent 0..agents-1, ``{frame: file}`` of one scene (empty for an agent without any of
    its frame folders); DataError for missing agent folders or files, or a scene no agent has."""
    found = []
    for agent in range(agents):  # a handful of agent folders
        folder = agent_dir(root, split_dir, agent)
        if not folder.is_dir():
            raise DataError(
                f"V2X-Sim agent folder '{folder}' is missing. Expected one folder per agent, agent0 (the RSU) to "
                f"agent{agents - 1}, under '{root / split_dir}' (data.agents={agents}; data.split_dirs names the split folders)."
            )
        frames = {}
        for entry in folder.iterdir():
            match = _FOLDER.match(entry.name)
            if match and int(match.group(1)) == scene and entry.is_dir():
                frames[int(match.group(2))] = entry / FILE_NAME
        missing = [str(p) for p in frames.values() if not p.is_file()]
        if missing:
            raise DataError(f"V2X-Sim frame folder(s) without their {FILE_NAME}: {', '.join(missing[:3])}.")
        found.append(frames)
    if not any(found):
        raise DataError(
            f"Scene {scene} has no frame folders '{scene}_<frame>' in any agent folder under '{root / split_dir}'. "
            "Check the scene lists in data.scenes against the data on disk (the tool writes each scene into the "
            "folder of its split list; placeholder files are expected even for absent agents)."
        )
    return found
