"""V2X-Sim as a Lightning data module (registry: ``data/v2xsim``).

The shared ``CollabDataModule`` holds the channels (``train_channel`` for the latency curriculum,
``reach``), the loaders and resumable sampling; only where scenes come from differs. ``prepare_data``
converts every scene of every split once into the cache (``data.cache_dir``, else
``$LATCOOP_CACHE``, else ``~/.cache/latcoop``); ``setup`` memory-maps the converted scenes.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Optional

import numpy as np

from latcoop.core.errors import ConfigError
from latcoop.core.registry import register
from latcoop.data.base import SPLITS, CollabDataModule
from latcoop.data.progress import progress
from latcoop.data.v2xsim.convert import cache_key, cached_scene, convert_scene, store_scene
from latcoop.data.v2xsim.dataset import V2XSimCollabDataset
from latcoop.data.v2xsim.format import RELEASE_ANCHORS
from latcoop.data.v2xsim.layout import check_root
from latcoop.data.world.cache import cache_root
from latcoop.data.world.config import GridConfig, _plain
from latcoop.latency.channel.base import Channel
from latcoop.latency.frames import FRAME_S, MAX_TAU
from latcoop.latency.pose_error.base import PoseError

# The published V2X-Sim 2.0 split (80 / 10 / 10 scenes): coperception's scene lists, which its
# create_data_det.py reads to put each scene in its split folder (source named in the file).
SCENE_SPLIT_FILE = Path(__file__).with_name("scene_split.json")


def published_scenes() -> dict[str, list[int]]:
    """{split: scene ids} of the tool's lists (train 80, val 10, test 10 scenes)."""
    lists = json.loads(SCENE_SPLIT_FILE.read_text())
    return {split: list(lists[split]) for split in SPLITS}


@register("data", "v2xsim")
class V2XSimDataModule(CollabDataModule):
    """Collaborative batches (``CollabBatch``) from the coperception-preprocessed V2X-Sim detection data."""

    source = "V2X-Sim 2.0"  # recorded at 5 Hz, the rate the synthetic world copies (latcoop.latency.frames.FRAME_S)

    def __init__(
        self,
        channel: Channel,
        root: Optional[str],
        grid: dict,
        history: int = 3,
        max_tau: int = MAX_TAU,
        batch_size: int = 4,
        num_workers: int = 0,
        cache_dir: Optional[str] = None,
        scenes: Optional[dict] = None,
        split_dirs: Optional[dict] = None,
        agents: int = 6,
        rsu_agent: int = 0,
        anchors: Optional[list] = None,
        boxes_mirrored: bool = True,
        own_car: bool = False,
        shuffle_seed: int = 0,
        pose_error: Optional[PoseError] = None,
        frame_s: float = FRAME_S,
    ) -> None:
        super().__init__(channel, history, max_tau, batch_size, num_workers, cache_dir, shuffle_seed, pose_error, frame_s)
        grid = dict(_plain(grid) or {})
        unknown = sorted(set(grid) - {"range", "cell", "z_cells"})
        if unknown:
            raise ConfigError(f"data.grid has unknown key(s) {', '.join(unknown)} for V2X-Sim; it takes range, cell and z_cells.")
        self.grid = GridConfig(**{k: (int(v) if k == "z_cells" else float(v)) for k, v in grid.items()})
        cells = 2 * self.grid.range / self.grid.cell
        if self.grid.cell <= 0 or abs(cells - round(cells)) > 1e-6 or self.grid.z_cells < 1:
            raise ConfigError(f"data.grid={grid}: cell must divide 2 * range into whole cells and z_cells must be >= 1.")
        self.root = root
        self.scenes = _scene_lists(scenes)
        self.split_dirs = {s: str((_plain(split_dirs) or {}).get(s, s)) for s in SPLITS}
        for split, name in self.split_dirs.items():
            # the reader opens pickles (which can run code) only from folders inside data.root
            if not name or Path(name).is_absolute() or ".." in Path(name).parts:
                raise ConfigError(
                    f"data.split_dirs.{split}={name!r}: name a folder inside data.root (e.g. {split}); "
                    "absolute paths and '..' are refused, so files are only read from the configured root."
                )
        self.agents, self.rsu_agent = int(agents), int(rsu_agent)
        if self.agents < 2 or not 0 <= self.rsu_agent < self.agents:
            raise ConfigError(f"data.agents={agents} must be >= 2 and data.rsu_agent={rsu_agent} one of them (0 in the release).")
        self.anchors = np.asarray(_plain(anchors) if anchors is not None else RELEASE_ANCHORS, dtype=np.float64)
        if self.anchors.ndim != 2 or self.anchors.shape[1] != 3:
            raise ConfigError(f"data.anchors must be a list of [w, l, angle] (the release's anchor_size), got {anchors!r}.")
        self.boxes_mirrored, self.own_car = bool(boxes_mirrored), bool(own_car)

    @property
    def num_agents(self) -> int:
        return self.agents

    @property
    def range_m(self) -> float:
        return self.grid.range

    def _settings(self) -> dict[str, Any]:
        return {
            "grid": [self.grid.range, self.grid.cell, self.grid.z_cells],
            "agents": self.agents,
            "rsu": self.rsu_agent,
            "anchors": self.anchors.round(9).tolist(),
            "mirrored": self.boxes_mirrored,
            "own_car": self.own_car,
        }

    def _scene(self, split: str, scene: int, load: bool = True) -> Optional[dict]:
        """One converted scene, from the cache or converted now (and cached)."""
        root = check_root(self.root)
        cache = cache_root(self.cache_dir) / "v2xsim"
        key = cache_key(root, self.split_dirs[split], scene, self._settings())
        found = cached_scene(cache, key)
        if found is None:
            converted = convert_scene(
                root, self.split_dirs[split], scene, self.agents, self.rsu_agent, self.grid, self.anchors, self.boxes_mirrored, self.own_car
            )
            store_scene(cache, key, converted)
            found = cached_scene(cache, key) if load else None
        return found if load else None

    def prepare_data(self) -> list[Path]:
        """Convert every scene of every split that is not cached yet."""
        check_root(self.root)
        jobs = [(split, scene) for split in SPLITS for scene in self.scenes[split]]
        for split, scene in progress(jobs, "V2X-Sim scenes"):
            self._scene(split, scene, load=False)
        return []

    def load_split(self, split: str) -> list[dict]:
        return [self._scene(split, scene) for scene in self.scenes[split]]

    def make_dataset(self, split: str, channel: Channel) -> V2XSimCollabDataset:
        return V2XSimCollabDataset(self.load_split(split), self.grid, split, self.history, self.reach, channel, self.pose_error)


def _scene_lists(scenes: Any) -> dict[str, list[int]]:
    """{split: [scene ids]}; a split not given (or null) takes the tool's list; splits must not share scenes."""
    given = dict(_plain(scenes) or {})
    unknown = sorted(set(given) - set(SPLITS))
    if unknown:
        raise ConfigError(f"data.scenes has unknown split(s) {', '.join(map(str, unknown))}; it takes {', '.join(SPLITS)}.")
    lists, published = {}, published_scenes()
    for split in SPLITS:
        values = given.get(split)
        values = published[split] if values is None else values
        if not isinstance(values, (list, tuple)) or not values or not all(isinstance(v, int) and not isinstance(v, bool) for v in values):
            raise ConfigError(f"data.scenes.{split} must be a non-empty list of integer scene ids, got {values!r}.")
        lists[split] = [int(v) for v in values]
    for a in SPLITS:
        for b in SPLITS:
            shared = sorted(set(lists[a]) & set(lists[b])) if a < b else []
            if shared:
                raise ConfigError(f"data.scenes.{a} and data.scenes.{b} share scene(s) {shared[:5]}; splits must be disjoint.")
    return lists
