"""The synthetic world as a Lightning data module (registry: ``data/synthetic``).

``prepare_data`` fills the scene cache (generating only missing or invalid scenes); ``setup`` loads
the split(s) into memory (bit-packed grids). Channels, loaders and resumable sampling are the shared
``CollabDataModule``'s. Every split uses the configured pose-error model (``pose_error=...``,
injected like the channel).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Optional

from latcoop.core.errors import ConfigError
from latcoop.core.registry import register
from latcoop.data.base import SPLITS, CollabDataModule
from latcoop.data.groundtruth import check_rule
from latcoop.data.synthetic.dataset import SyntheticCollabDataset
from latcoop.data.world.cache import cache_root, ensure_scene, ensure_scenes
from latcoop.data.world.config import WorldConfig, _plain, world_config
from latcoop.latency.channel.base import Channel
from latcoop.latency.frames import FRAME_S, MAX_TAU
from latcoop.latency.pose_error.base import PoseError


def split_plan(scenes: Any, seeds: Any) -> dict[str, tuple[int, int]]:
    """{split: (seed, scene count)}; splits must use different seeds so they hold different scenes."""
    scenes, seeds = dict(_plain(scenes) or {}), dict(_plain(seeds) or {})
    missing = [s for s in SPLITS if s not in scenes or s not in seeds]
    if missing:
        raise ConfigError(f"data.scenes and data.seeds need an entry for each of {', '.join(SPLITS)}; missing: {', '.join(missing)}.")
    if len({int(seeds[s]) for s in SPLITS}) < len(SPLITS):
        raise ConfigError(f"data.seeds must differ between splits so train/val/test are different scenes; got {seeds}.")
    for s in SPLITS:
        if int(scenes[s]) < 1:
            raise ConfigError(f"data.scenes.{s}={scenes[s]}: each split needs at least one scene.")
    return {s: (int(seeds[s]), int(scenes[s])) for s in SPLITS}


@register("data", "synthetic")
class SyntheticDataModule(CollabDataModule):
    """Collaborative batches (``CollabBatch``) from the embedded synthetic V2X world."""

    source = "the synthetic world"  # its physics runs at latcoop.latency.frames.FRAME_S

    def __init__(
        self,
        channel: Channel,
        grid: dict,
        history: int = 3,
        max_tau: int = MAX_TAU,
        batch_size: int = 4,
        num_workers: int = 0,
        cache_dir: Optional[str] = None,
        gt_rule: str = "visible",
        frames: int = 40,
        scenes: Optional[dict] = None,
        seeds: Optional[dict] = None,
        town: Optional[dict] = None,
        traffic: Optional[dict] = None,
        agents: Optional[dict] = None,
        lidar: Optional[dict] = None,
        timing: Optional[dict] = None,
        shuffle_seed: int = 0,
        supervision: str = "current",
        pose_error: Optional[PoseError] = None,
        motion_flow: bool = False,
        forward_motion: bool = False,
        frame_s: float = FRAME_S,
    ) -> None:
        super().__init__(channel, history, max_tau, batch_size, num_workers, cache_dir, shuffle_seed, pose_error, frame_s)
        self.motion_flow = bool(motion_flow)  # batches carry the world's motion (latcoop.data.motion.motion_flow)
        self.forward_motion = bool(forward_motion)  # ... and the tracks' future (latcoop.data.motion.forward_motion)
        self.supervision = supervision
        self.world: WorldConfig = world_config(frames=frames, town=town, traffic=traffic, agents=agents, lidar=lidar, grid=grid, timing=timing)
        self.plan = split_plan(scenes or {"train": 8, "val": 2, "test": 2}, seeds or {"train": 0, "val": 1, "test": 2})
        self.gt_rule = check_rule(gt_rule)

    @property
    def num_agents(self) -> int:
        return self.world.agents.count

    @property
    def range_m(self) -> float:
        return self.world.grid.range

    # -- Lightning hooks --------------------------------------------------------------------
    def prepare_data(self) -> list[Path]:
        """Generate every missing or invalid scene of every split; returns all scene files."""
        jobs = [(split, seed, i) for split, (seed, count) in self.plan.items() for i in range(count)]
        return ensure_scenes(self.world, cache_root(self.cache_dir), jobs, f"scenes world-{self.world.key()}")

    def load_split(self, split: str) -> list[dict]:
        seed, count = self.plan[split]
        root = cache_root(self.cache_dir)
        return [ensure_scene(self.world, root, split, seed, i)[1] for i in range(count)]

    def make_dataset(self, split: str, channel: Channel) -> SyntheticCollabDataset:
        return SyntheticCollabDataset(
            self.load_split(split), self.world, split, self.history, self.reach, channel, self.gt_rule,
            self.supervision, self.pose_error, self.motion_flow, self.forward_motion,
        )
