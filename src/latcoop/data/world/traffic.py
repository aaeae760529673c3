"""Traffic: parked cars at the kerbs and moving cars that follow lanes, queue and turn.

Moving cars follow their route (town.Route) with a simple car-following rule along the path
(keep ``min_gap`` plus a ``headway`` time gap to whatever car lies on the path ahead), slow down
for turns, and cross intersections in compatible groups: cars from one approach, or from two
opposite approaches when none of them turns left, may share an intersection box; a group holds
it at most ``green_max`` seconds at a stretch, and a car only enters when its exit lane has room. A final separating-axis check rolls back any move that would make
two footprints overlap, so boxes never overlap.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from latcoop.core.errors import ConfigError
from latcoop.data.world.boxes import overlap_matrix
from latcoop.data.world.config import TrafficConfig
from latcoop.data.world.town import DIRECTIONS, Town
from latcoop.latency.frames import FRAME_S  # the world runs at V2X-Sim's 5 Hz

WARMUP_S = 4.0  # simulated before the first frame so queues and speeds are settled
LOOKAHEAD_M = 30.0  # path length checked for leaders
LOOKAHEAD_STEP_M = 1.0


@dataclass
class Traffic:
    """All cars of a scene, moving cars first: boxes per frame, heights, parked flags, speeds."""

    boxes: np.ndarray  # [T, N, 5] world (x, y, length, width, yaw)
    heights: np.ndarray  # [N]
    parked: np.ndarray  # [N] bool
    speed: np.ndarray  # [T, N] m/s


def _fits(box: np.ndarray, placed: list[np.ndarray], margin: float) -> bool:
    return not placed or not overlap_matrix(box[None], np.array(placed), margin).any()


def _place_parked(town: Town, cfg: TrafficConfig, sizes: np.ndarray, rng: np.random.Generator) -> list[np.ndarray]:
    slots = town.parking_slots()
    placed: list[np.ndarray] = []
    for length, width in sizes:
        for _ in range(200):
            start, d, usable = slots[int(rng.integers(len(slots)))]
            if usable < length:
                continue
            centre = start + d * rng.uniform(length / 2, usable - length / 2)
            box = np.array([centre[0], centre[1], length, width, np.arctan2(d[1], d[0])])
            if _fits(box, placed, 0.4):
                placed.append(box)
                break
        else:
            raise ConfigError(
                f"Cannot fit {len(sizes)} parked cars along the kerbs (placed {len(placed)}): lower "
                "data.traffic.parked or make the town bigger (data.town.blocks / block_size)."
            )
    return placed


def _place_moving(town: Town, cfg: TrafficConfig, sizes: np.ndarray, occupied: list[np.ndarray], rng: np.random.Generator):
    """Spawn moving cars on random lanes without overlaps; returns (edges, start s along the edge)."""
    placed = list(occupied)
    edges, starts = [], []
    lane = town.lane_length()
    if lane < cfg.length[1] + 2:
        raise ConfigError(f"Lanes of {lane:.1f} m cannot hold cars of {cfg.length[1]:.1f} m: enlarge data.town.block_size.")
    for length, width in sizes:
        for _ in range(200):
            a, b = town.random_edge(rng)
            s = rng.uniform(length / 2 + 1, lane - length / 2 - 1)
            start, d = town.lane_start(a, b)
            centre = start + d * s
            box = np.array([centre[0], centre[1], length, width, np.arctan2(d[1], d[0])])
            if _fits(box, placed, cfg.min_gap / 2):
                placed.append(box)
                edges.append((a, b))
                starts.append(s)
                break
        else:
            raise ConfigError(
                f"Cannot fit {len(sizes)} moving cars on the lanes (placed {len(edges)}) with gaps of "
                f"{cfg.min_gap} m: lower data.traffic.moving or make the town bigger (data.town.blocks / block_size)."
            )
    return edges, np.array(starts)


class _Simulation:
    """State and one time step of the moving cars (vectorised over cars)."""

    def __init__(self, town: Town, cfg: TrafficConfig, routes, s0, dims, v_des, v0, parked_boxes) -> None:
        self.town, self.cfg = town, cfg
        self.step_m = routes[0].step
        self.n = len(routes)
        lengths = np.array([len(r.points) for r in routes])
        self.offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]])
        self.last = lengths - 2
        self.points = np.concatenate([r.points for r in routes])
        emax = max(len(r.events) for r in routes) + 1
        self.events = np.full((self.n, emax, 8), np.inf)
        for i, r in enumerate(routes):
            self.events[i, : len(r.events)] = r.events
        self.s, self.v, self.v_des = s0.astype(float), v0.astype(float), v_des
        self.length, self.width = dims[:, 0], dims[:, 1]
        self.parked = np.asarray(parked_boxes, dtype=float).reshape(-1, 5)
        self.next_event = np.zeros(self.n, dtype=int)  # first intersection not yet granted
        self.inside: dict[int, list[tuple[int, float, int, bool]]] = {}  # node -> [(car, s_exit, heading, left)]
        self.owner: dict[int, tuple[int, float]] = {}  # node -> (axis of the group holding it, since)
        self.waiting = np.full(self.n, np.inf)
        self.now = 0.0

    def _at(self, s: np.ndarray, rows: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Positions [..., 2] and headings [...] at path positions ``s`` of cars ``rows``."""
        rows = np.arange(self.n) if rows is None else rows
        u = s / self.step_m
        idx = np.clip(np.floor(u).astype(int), 0, self.last[rows].reshape(rows.shape + (1,) * (s.ndim - rows.ndim)))
        g = self.offsets[rows].reshape(idx.shape[: rows.ndim] + (1,) * (s.ndim - rows.ndim)) + idx
        frac = np.clip(u - idx, 0.0, 1.0)[..., None]
        p0, p1 = self.points[g], self.points[g + 1]
        d = p1 - p0
        return p0 + frac * d, np.arctan2(d[..., 1], d[..., 0])

    def boxes(self) -> np.ndarray:
        xy, yaw = self._at(self.s)
        return np.column_stack([xy, self.length, self.width, yaw])

    def _leader_gaps(self, all_boxes: np.ndarray) -> np.ndarray:
        """Bumper-to-bumper distance along each car's path to the nearest car on it (inf if none)."""
        ahead = np.arange(0.0, LOOKAHEAD_M, LOOKAHEAD_STEP_M)
        s_path = self.s[:, None] + ahead[None]  # [n, K]
        p, h = self._at(s_path)  # [n, K, 2], [n, K]
        hx, hy = np.cos(h), np.sin(h)
        rel = all_boxes[None, None, :, :2] - p[:, :, None, :]  # [n, K, N, 2]
        along = rel[..., 0] * hx[..., None] + rel[..., 1] * hy[..., None]
        across = np.abs(-rel[..., 0] * hy[..., None] + rel[..., 1] * hx[..., None])
        reach = (self.width[:, None, None] + all_boxes[None, None, :, 3]) / 2 + 0.3
        on_path = (np.abs(along) <= LOOKAHEAD_STEP_M / 2) & (across < reach)
        on_path[np.arange(self.n), :, np.arange(self.n)] = False  # a car is not its own leader
        dist = ahead[None, :, None] + along  # centre distance along the path
        gap = dist - (self.length[:, None, None] + all_boxes[None, None, :, 2]) / 2
        gap = np.where(on_path & (dist > 0), gap, np.inf)
        return gap.min(axis=(1, 2))

    def _exit_clear(self, car: int, event: np.ndarray, all_boxes: np.ndarray) -> bool:
        start = event[5:7]
        d = DIRECTIONS[int(event[7])]
        rel = all_boxes[:, :2] - start
        along, across = rel @ d, np.abs(rel @ np.array([d[1], -d[0]]))
        need = self.length[car] + self.cfg.min_gap + 1.5
        blocked = (along > -1.0) & (along < need) & (across < self.town.cfg.lane_width / 2)
        blocked[car] = False
        return not blocked.any()

    def _intersections(self, all_boxes: np.ndarray, dt: float) -> None:
        """Release boxes cars have left, then grant requests (longest waiting first)."""
        for node in list(self.inside):
            self.inside[node] = [e for e in self.inside[node] if self.s[e[0]] - self.length[e[0]] / 2 <= e[1]]
            if not self.inside[node]:
                del self.inside[node]
                self.owner.pop(node, None)
        rows = np.arange(self.n)
        ev = self.events[rows, self.next_event]
        front = self.s + self.length / 2
        decide = ev[:, 0] - front <= self.v**2 / (2 * self.cfg.brake) + self.v * dt + 1.0
        requesters = np.flatnonzero(decide & np.isfinite(ev[:, 0]))
        self.waiting[requesters] = np.minimum(self.waiting[requesters], self.now)
        for car in requesters[np.argsort(self.waiting[requesters], kind="stable")]:
            event = ev[car]
            node, heading, left = int(event[2]), int(event[3]) % 4, event[4] == 2.0
            own = self.owner.get(node)
            if own is not None:
                fresh = self.now - own[1] < self.cfg.green_max
                # same approach always fits; the opposite approach only if nobody turns left
                fits = all(h == heading or (h == (heading + 2) % 4 and not (lt or left)) for _, _, h, lt in self.inside[node])
                if not (fresh and fits and own[0] == heading % 2):
                    continue
            if not self._exit_clear(car, event, all_boxes):
                continue
            if own is None:
                self.owner[node] = (heading % 2, self.now)
            self.inside.setdefault(node, []).append((int(car), float(event[1]), heading, bool(left)))
            self.next_event[car] += 1
            self.waiting[car] = np.inf

    def step(self, dt: float) -> None:
        c = self.cfg
        moving = self.boxes()
        all_boxes = np.concatenate([moving, self.parked])
        self._intersections(all_boxes, dt)
        rows = np.arange(self.n)
        gap = self._leader_gaps(all_boxes)
        front = self.s + self.length / 2
        pending = self.events[rows, self.next_event]  # not granted: stop before it
        granted = self.events[rows, np.maximum(self.next_event - 1, 0)]
        granted = np.where((self.next_event > 0)[:, None], granted, np.inf)
        d_stop = np.where(np.isfinite(pending[:, 0]), pending[:, 0] - front - 0.5, np.inf)
        v = np.minimum(self.v_des, self.v + c.accel * dt)
        v = np.minimum(v, np.maximum(gap - c.min_gap, 0.0) / c.headway)
        v = np.minimum(v, np.sqrt(2 * c.brake * np.maximum(d_stop, 0.0)))
        for ev in (pending, granted):  # slow down before and inside turns
            in_turn = (ev[:, 4] > 0) & (self.s - self.length / 2 <= ev[:, 1])
            v_turn = np.sqrt(c.turn_speed**2 + 2 * c.brake * np.maximum(ev[:, 0] - front, 0.0))
            v = np.where(in_turn, np.minimum(v, v_turn), v)
        v = np.maximum(v, 0.0)
        advance = np.minimum(v * dt, np.maximum(np.minimum(gap - c.min_gap / 2, d_stop), 0.0))
        advance = np.minimum(advance, np.maximum(self.last * self.step_m - self.s, 0.0))
        s_new = self.s + advance
        s_new = self._no_overlap(s_new)
        self.v = (s_new - self.s) / dt
        self.s = s_new
        self.now += dt

    def _no_overlap(self, s_new: np.ndarray) -> np.ndarray:
        """Roll back moves that would make footprints overlap (old positions never overlap)."""
        s_new = s_new.copy()
        for _ in range(self.n + 1):
            xy, yaw = self._at(s_new)
            moving = np.column_stack([xy, self.length, self.width, yaw])
            all_boxes = np.concatenate([moving, self.parked])
            hit = overlap_matrix(moving, all_boxes)
            hit[np.arange(self.n), np.arange(self.n)] = False
            # every car whose move causes an overlap stays where it was (and so stops); repeat
            # until nothing overlaps, which at worst restores the previous, overlap-free state
            culprit = hit.any(axis=1) & (s_new != self.s)
            if not culprit.any():
                return s_new
            s_new[culprit] = self.s[culprit]
        return self.s.copy()


def simulate(town: Town, cfg: TrafficConfig, frames: int, rng: np.random.Generator) -> Traffic:
    """Simulate ``frames`` frames (after a warm-up) of the town's traffic."""
    total = cfg.moving + cfg.parked
    dims = np.column_stack([rng.uniform(*cfg.length, total), rng.uniform(*cfg.width, total)])
    heights = rng.uniform(*cfg.height, total)
    parked = _place_parked(town, cfg, dims[cfg.moving :], rng)
    edges, s0 = _place_moving(town, cfg, dims[: cfg.moving], parked, rng)
    duration = frames * FRAME_S + WARMUP_S
    min_length = cfg.speed[1] * duration + 2 * town.pitch
    routes = [town.route(a, b, min_length, cfg.turn_prob, rng) for a, b in edges]
    v_des = rng.uniform(*cfg.speed, cfg.moving)
    sim = _Simulation(town, cfg, routes, s0, dims[: cfg.moving], v_des, v_des * rng.uniform(0.3, 1.0, cfg.moving), parked)
    dt = FRAME_S / cfg.substeps
    for _ in range(int(round(WARMUP_S / FRAME_S)) * cfg.substeps):
        sim.step(dt)
    parked_boxes = np.asarray(parked, dtype=float).reshape(-1, 5)
    boxes = np.zeros((frames, total, 5))
    speed = np.zeros((frames, total))
    for f in range(frames):
        if f:
            for _ in range(cfg.substeps):
                sim.step(dt)
        boxes[f, : cfg.moving] = sim.boxes()
        boxes[f, cfg.moving :] = parked_boxes
        speed[f, : cfg.moving] = sim.v
    flags = np.zeros(total, dtype=bool)
    flags[cfg.moving :] = True
    return Traffic(boxes=boxes, heights=heights, parked=flags, speed=speed)
