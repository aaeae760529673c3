"""The world's configuration: typed, validated views of the ``data`` YAML's world keys.

Every value has a default, so a preset only names what it changes. Unknown keys are an error
(a typo must never be silently ignored), and impossible values raise one clear ConfigError.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from latcoop.core.errors import ConfigError
from latcoop.data.world.timing import TimingConfig

# Bump whenever the generator or the file layout changes: old cache files are then regenerated.
FORMAT_VERSION = 1


@dataclass(frozen=True)
class TownConfig:
    """A square grid of two-way roads: ``blocks`` x ``blocks`` city blocks with one building each."""

    blocks: int = 3  # city blocks per side (roads per side = blocks + 1)
    block_size: float = 24.0  # side of a block between road edges (m)
    lane_width: float = 3.5  # one driving lane per direction (m)
    parking_width: float = 2.5  # a parking strip at each kerb (m)
    sidewalk: float = 1.5  # setback between road edge and building (m)
    building_height: tuple[float, float] = (8.0, 20.0)  # uniform range (m)
    open_lot_prob: float = 0.0  # chance that a block has no building (a park / car park)

    @property
    def road_width(self) -> float:
        return 2.0 * (self.lane_width + self.parking_width)

    @property
    def pitch(self) -> float:
        """Distance between neighbouring road centre lines."""
        return self.block_size + self.road_width


@dataclass(frozen=True)
class TrafficConfig:
    """Moving and parked cars, their sizes and driving behaviour."""

    moving: int = 24  # moving cars in the town
    parked: int = 40  # parked cars along the kerbs
    speed: tuple[float, float] = (5.0, 15.0)  # desired speed range (m/s)
    turn_speed: float = 7.0  # speed limit inside turns (m/s)
    turn_prob: float = 0.5  # chance of turning (left or right) at an intersection
    length: tuple[float, float] = (3.8, 5.2)  # car length range (m)
    width: tuple[float, float] = (1.7, 2.1)  # car width range (m)
    height: tuple[float, float] = (1.4, 1.8)  # car height range (m)
    min_gap: float = 2.0  # bumper-to-bumper gap kept while queueing (m)
    headway: float = 0.8  # time gap kept while following (s)
    accel: float = 2.5  # acceleration (m/s^2)
    brake: float = 5.0  # comfortable braking used to plan stops (m/s^2)
    green_max: float = 6.0  # longest time one approach may keep an intersection (s)
    substeps: int = 2  # simulation steps per 0.2 s frame


@dataclass(frozen=True)
class AgentsConfig:
    """Connected vehicles (chosen among the moving cars) and one road-side unit."""

    vehicles: int = 4  # connected vehicles per scene (each can be the ego)
    rsu: bool = True  # one road-side unit at an intersection
    vehicle_sensor_height: float = 2.0  # LiDAR height above ground on a car (m)
    rsu_height: float = 5.0  # the RSU's raised sensor (m)
    radius: float = 60.0  # vehicles are drawn among moving cars staying (on average) this near the RSU (m)

    @property
    def count(self) -> int:
        return self.vehicles + int(self.rsu)


@dataclass(frozen=True)
class LidarConfig:
    """A spinning LiDAR (defaults close to V2X-Sim's 32-channel, 70 m CARLA sensor)."""

    channels: int = 32
    fov_up: float = 10.0  # degrees
    fov_down: float = -30.0  # degrees
    azimuth_step: float = 0.5  # degrees between firings of one channel
    max_range: float = 70.0  # metres (3-D distance)
    range_noise: float = 0.02  # std of Gaussian range noise (m)


@dataclass(frozen=True)
class GridConfig:
    """The BEV occupancy grid ``[Z, H, W]`` over x, y in ``[-range, range]`` and z in ``[z_min, z_max)``.

    Points below ``z_min`` (ground returns) and above ``z_max`` are dropped.
    """

    range: float = 32.0
    cell: float = 0.5
    z_cells: int = 8
    z_min: float = 0.2
    z_max: float = 5.0

    def __post_init__(self) -> None:
        for key in ("range", "cell"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < float("inf"):
                raise ConfigError(f"data.grid.{key}={value!r}: it must be a positive number of metres (default {getattr(GridConfig, key)}).")
        if isinstance(self.z_cells, bool) or not isinstance(self.z_cells, int) or self.z_cells < 1:
            raise ConfigError(f"data.grid.z_cells={self.z_cells!r}: the grid needs a whole number >= 1 of height cells (default 8).")
        if not self.z_min < self.z_max:
            raise ConfigError(f"data.grid.z_min={self.z_min} and z_max={self.z_max}: z_min must be below z_max.")

    @property
    def cells(self) -> int:
        return int(round(2 * self.range / self.cell))

    @property
    def z_cell(self) -> float:
        return (self.z_max - self.z_min) / self.z_cells


@dataclass(frozen=True)
class WorldConfig:
    """Everything that decides a scene's content (and therefore its cache key)."""

    frames: int = 40
    town: TownConfig = field(default_factory=TownConfig)
    traffic: TrafficConfig = field(default_factory=TrafficConfig)
    agents: AgentsConfig = field(default_factory=AgentsConfig)
    lidar: LidarConfig = field(default_factory=LidarConfig)
    grid: GridConfig = field(default_factory=GridConfig)
    timing: TimingConfig = field(default_factory=TimingConfig)

    def key(self) -> str:
        """A short hash of the full config plus the file format version (the cache key); a
        synchronised world keeps the key it had before sensors had phases."""
        content = dataclasses.asdict(self)
        if self.timing.synchronised:
            del content["timing"]
        text = json.dumps({"format": FORMAT_VERSION, **content}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def _plain(value: Any) -> Any:
    """OmegaConf containers -> plain Python (without importing omegaconf when not needed)."""
    try:
        from omegaconf import DictConfig, ListConfig, OmegaConf

        if isinstance(value, (DictConfig, ListConfig)):
            return OmegaConf.to_container(value, resolve=True)
    except ImportError:  # pragma: no cover - omegaconf is a dependency
        pass
    return value


def _section(cls: type, values: Mapping[str, Any] | None, where: str) -> Any:
    """Build dataclass ``cls`` from a mapping, rejecting unknown keys with the valid ones listed."""
    values = dict(_plain(values) or {})
    known = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise ConfigError(
            f"data.{where} has unknown key(s) {', '.join(unknown)}. Valid keys: {', '.join(sorted(known))}."
        )
    for name, value in list(values.items()):
        default = known[name].default
        if isinstance(default, tuple):
            if not isinstance(value, (list, tuple)) or len(value) != len(default):
                raise ConfigError(f"data.{where}.{name} must be a list of {len(default)} numbers, got {value!r}.")
            values[name] = tuple(float(v) for v in value)
            if values[name][0] > values[name][1]:
                raise ConfigError(f"data.{where}.{name} must be [low, high] with low <= high, got {value!r}.")
    return cls(**values)


def world_config(
    frames: int = 40,
    town: Mapping | None = None,
    traffic: Mapping | None = None,
    agents: Mapping | None = None,
    lidar: Mapping | None = None,
    grid: Mapping | None = None,
    timing: Mapping | None = None,
) -> WorldConfig:
    """Validated WorldConfig from the data YAML's sections (missing keys take defaults)."""
    grid = {k: v for k, v in dict(_plain(grid) or {}).items()}
    cfg = WorldConfig(
        frames=int(frames),
        town=_section(TownConfig, town, "town"),
        traffic=_section(TrafficConfig, traffic, "traffic"),
        agents=_section(AgentsConfig, agents, "agents"),
        lidar=_section(LidarConfig, lidar, "lidar"),
        grid=_section(GridConfig, grid, "grid"),
        timing=_section(TimingConfig, timing, "timing"),
    )
    _validate(cfg)
    return cfg


def _validate(cfg: WorldConfig) -> None:
    """Impossible combinations, each with the fix."""
    g, t, a, tr, li = cfg.grid, cfg.town, cfg.agents, cfg.traffic, cfg.lidar
    cells = 2 * g.range / g.cell
    if abs(cells - round(cells)) > 1e-6 or g.cell <= 0:
        raise ConfigError(f"data.grid.cell={g.cell} must divide 2 * data.grid.range={2 * g.range} into whole cells.")
    if g.z_cells < 1 or g.z_max <= g.z_min:
        raise ConfigError(
            f"data.grid needs z_cells >= 1 and z_max > z_min, got z_cells={g.z_cells}, "
            f"z_min={g.z_min}, z_max={g.z_max}."
        )
    if cfg.frames < 2:
        raise ConfigError(f"data.frames={cfg.frames}: a scene needs at least 2 frames.")
    if t.blocks < 1 or t.block_size <= 2 * t.sidewalk:
        raise ConfigError(
            f"data.town needs blocks >= 1 and block_size > 2 * sidewalk, got blocks={t.blocks}, "
            f"block_size={t.block_size}, sidewalk={t.sidewalk}."
        )
    if tr.width[1] > t.lane_width - 0.3 or tr.width[1] > t.parking_width + 0.4:
        raise ConfigError(
            f"Cars up to {tr.width[1]} m wide do not fit lanes of {t.lane_width} m / parking strips of "
            f"{t.parking_width} m: widen data.town.lane_width/parking_width or narrow data.traffic.width."
        )
    if a.vehicles < 1:
        raise ConfigError(f"data.agents.vehicles={a.vehicles}: at least one connected vehicle (the ego) is needed.")
    if a.count < 2:
        raise ConfigError("A collaborative world needs at least two agents: add vehicles or set data.agents.rsu=true.")
    if a.vehicles > tr.moving:
        raise ConfigError(
            f"data.agents.vehicles={a.vehicles} connected vehicles are chosen among the moving cars, but "
            f"data.traffic.moving={tr.moving}. Raise traffic.moving or lower agents.vehicles."
        )
    if a.vehicle_sensor_height <= tr.height[1]:
        raise ConfigError(
            f"data.agents.vehicle_sensor_height={a.vehicle_sensor_height} must be above the tallest car "
            f"(data.traffic.height max {tr.height[1]} m) so the sensor sits on the roof."
        )
    if li.channels < 1 or li.azimuth_step <= 0 or li.fov_up <= li.fov_down or li.max_range <= 0:
        raise ConfigError(
            f"data.lidar needs channels >= 1, azimuth_step > 0, fov_up > fov_down and max_range > 0; got {li}."
        )
    if isinstance(cfg.timing.phase, tuple) and len(cfg.timing.phase) != a.count:
        raise ConfigError(
            f"data.timing.phase lists {len(cfg.timing.phase)} phases for {a.count} agents (vehicles first, then the "
            "RSU): give one per agent, or use 'random'."
        )
    if tr.substeps < 1 or tr.speed[0] <= 0:
        raise ConfigError(f"data.traffic needs substeps >= 1 and a positive speed range, got {tr.substeps}, {tr.speed}.")
    if tr.speed[1] > MAX_SPEED or not 0 < tr.turn_speed <= MAX_SPEED:
        raise ConfigError(
            f"data.traffic.speed={list(tr.speed)} / turn_speed={tr.turn_speed} m/s: town traffic is simulated up to "
            f"{MAX_SPEED} m/s ({MAX_SPEED * 3.6:.0f} km/h); choose speeds in (0, {MAX_SPEED}]."
        )
    capacity = flow_capacity(t, tr)
    if tr.moving > capacity:
        raise ConfigError(
            f"data.traffic.moving={tr.moving} cars cannot flow: the town's lanes hold {jam_capacity(t, tr)} cars "
            f"bumper to bumper and traffic flows up to half of that ({capacity}). Lower data.traffic.moving to "
            f"<= {capacity}, or enlarge the town (data.town.blocks / block_size)."
        )


# Fastest desired or turning speed the car-following model is meant for (m/s).
MAX_SPEED = 25.0


def jam_capacity(town: TownConfig, traffic: TrafficConfig) -> int:
    """Cars the town's lanes hold standing bumper to bumper (longest cars, ``min_gap`` apart).

    The town has ``2 * (blocks + 1)`` roads of ``blocks`` segments, one lane per direction, each
    segment ``block_size`` long between intersections.
    """
    lanes = 2 * (town.blocks + 1) * town.blocks * 2
    per_lane = int(town.block_size // (traffic.length[1] + traffic.min_gap))
    return lanes * per_lane


def flow_capacity(town: TownConfig, traffic: TrafficConfig) -> int:
    """Moving cars the town takes while traffic still flows: half its jam capacity."""
    return jam_capacity(town, traffic) // 2
