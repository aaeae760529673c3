"""The town: a square grid of two-way roads, buildings on the blocks, lanes and routes.

Roads run along x = i * pitch and y = j * pitch (i, j = 0 .. blocks). Traffic drives on the
right: each road has one lane per direction plus a parking strip at each kerb. Intersections are
the road_width x road_width squares where roads cross.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from latcoop.data.world.config import TownConfig

# unit headings East, North, West, South
DIRECTIONS = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])


@dataclass
class Route:
    """A car's path: a dense polyline (``step`` m apart) and the intersections on it.

    ``events`` rows are (s_enter, s_exit, node_id, approach_id, turn, exit_x, exit_y, exit_dir):
    where the path enters/leaves an intersection box, which box, from which side (approach_id =
    node * 4 + heading index), whether it goes straight (0), turns right (1) or left (2), and where
    the lane it leaves on starts.
    """

    points: np.ndarray  # [P, 2]
    events: np.ndarray  # [E, 8]
    step: float

    @property
    def length(self) -> float:
        return (len(self.points) - 1) * self.step


class Town:
    """Road geometry and buildings of one scene."""

    def __init__(self, cfg: TownConfig, rng: np.random.Generator) -> None:
        self.cfg = cfg
        self.n = cfg.blocks + 1  # roads per side = nodes per side
        self.pitch = cfg.pitch
        self.half_road = cfg.road_width / 2
        self.buildings = self._buildings(rng)

    # -- layout -----------------------------------------------------------------------------
    def node_xy(self, node: int) -> np.ndarray:
        i, j = divmod(int(node), self.n)
        return np.array([i * self.pitch, j * self.pitch])

    def neighbours(self, node: int) -> list[int]:
        i, j = divmod(int(node), self.n)
        out = []
        for di, dj in ((1, 0), (0, 1), (-1, 0), (0, -1)):
            if 0 <= i + di < self.n and 0 <= j + dj < self.n:
                out.append((i + di) * self.n + (j + dj))
        return out

    def direction(self, a: int, b: int) -> int:
        """Index into DIRECTIONS of the heading from node a to neighbouring node b."""
        d = self.node_xy(b) - self.node_xy(a)
        return int(np.argmax(DIRECTIONS @ (d / np.linalg.norm(d))))

    def interior_nodes(self) -> list[int]:
        nodes = [i * self.n + j for i in range(1, self.n - 1) for j in range(1, self.n - 1)]
        return nodes or list(range(self.n * self.n))

    def _buildings(self, rng: np.random.Generator) -> np.ndarray:
        """[NB, 6] axis-aligned buildings (x, y, length, width, yaw=0, height), one per block."""
        c = self.cfg
        rows = []
        inset = self.half_road + c.sidewalk
        size = c.block_size - 2 * c.sidewalk
        for i in range(c.blocks):
            for j in range(c.blocks):
                height = rng.uniform(*c.building_height)
                if rng.random() < c.open_lot_prob:
                    continue
                x0, y0 = i * self.pitch + inset, j * self.pitch + inset
                rows.append([x0 + size / 2, y0 + size / 2, size, size, 0.0, height])
        return np.array(rows, dtype=np.float64).reshape(-1, 6)

    # -- lanes ------------------------------------------------------------------------------
    def lane_start(self, a: int, b: int, offset: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Start point and heading of the lane a -> b at the edge of a's intersection box."""
        d = DIRECTIONS[self.direction(a, b)]
        right = np.array([d[1], -d[0]])
        off = self.cfg.lane_width / 2 if offset is None else offset
        return self.node_xy(a) + right * off + d * self.half_road, d

    def lane_length(self) -> float:
        return self.pitch - 2 * self.half_road

    def random_edge(self, rng: np.random.Generator) -> tuple[int, int]:
        a = int(rng.integers(self.n * self.n))
        nb = self.neighbours(a)
        return a, nb[int(rng.integers(len(nb)))]

    def route(self, a: int, b: int, min_length: float, turn_prob: float, rng: np.random.Generator, step: float = 0.1) -> Route:
        """A random route starting at the beginning of lane a -> b, at least ``min_length`` long."""
        nodes = [a, b]
        points = []
        events = []
        start, d = self.lane_start(a, b)
        points.append(start)
        length = 0.0
        o, h = self.cfg.lane_width / 2, self.half_road
        while True:
            prev, cur = nodes[-2], nodes[-1]
            d1 = DIRECTIONS[self.direction(prev, cur)]
            r1 = np.array([d1[1], -d1[0]])
            end = self.node_xy(cur) + r1 * o - d1 * h
            length += np.linalg.norm(end - points[-1])
            points.append(end)
            if length >= min_length:
                break
            nxt = self._choose_next(prev, cur, turn_prob, rng)
            nodes.append(nxt)
            d2 = DIRECTIONS[self.direction(cur, nxt)]
            r2 = np.array([d2[1], -d2[0]])
            exit_point = self.node_xy(cur) + r2 * o + d2 * h
            turn = not np.allclose(d1, d2)
            s_enter = length
            if turn:  # quadratic Bezier through the corner of the two lane lines
                corner = end + d1 * float((exit_point - end) @ d1)
                u = np.linspace(0, 1, 10)[1:, None]
                curve = (1 - u) ** 2 * end + 2 * u * (1 - u) * corner + u**2 * exit_point
            else:
                curve = exit_point[None]
            for p in curve:
                length += np.linalg.norm(p - points[-1])
                points.append(p)
            approach = cur * 4 + self.direction(prev, cur)
            kind = 0.0 if not turn else (2.0 if d1[0] * d2[1] - d1[1] * d2[0] > 0 else 1.0)  # 1 right, 2 left
            events.append([s_enter, length, cur, approach, kind, exit_point[0], exit_point[1], self.direction(cur, nxt)])
        return Route(_resample(np.array(points), step), np.array(events, dtype=np.float64).reshape(-1, 8), step)

    def _choose_next(self, prev: int, cur: int, turn_prob: float, rng: np.random.Generator) -> int:
        options = [n for n in self.neighbours(cur) if n != prev]
        heading = self.direction(prev, cur)
        straight = [n for n in options if self.direction(cur, n) == heading]
        turns = [n for n in options if self.direction(cur, n) != heading]
        if straight and (not turns or rng.random() >= turn_prob):
            return straight[0]
        return turns[int(rng.integers(len(turns)))]

    def parking_slots(self) -> list[tuple[np.ndarray, np.ndarray, float]]:
        """Every kerb strip as (start point, heading, usable length), away from intersections."""
        c = self.cfg
        margin = 3.0  # keep parked cars out of the turning area
        out = []
        for a in range(self.n * self.n):
            for b in self.neighbours(a):
                start, d = self.lane_start(a, b, offset=c.lane_width + c.parking_width / 2)
                out.append((start + d * margin, d, self.lane_length() - 2 * margin))
        return out

    def rsu_pose(self, rng: np.random.Generator) -> np.ndarray:
        """(x, y, yaw) of a road-side unit on a sidewalk corner of an interior intersection, facing it."""
        node = self.interior_nodes()[int(rng.integers(len(self.interior_nodes())))]
        sx, sy = rng.choice([-1.0, 1.0], size=2)
        centre = self.node_xy(node)
        pos = centre + np.array([sx, sy]) * (self.half_road + self.cfg.sidewalk / 2)
        return np.array([pos[0], pos[1], np.arctan2(-sy, -sx)])


def _resample(points: np.ndarray, step: float) -> np.ndarray:
    """Points every ``step`` metres along a polyline."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    keep = np.concatenate([[True], seg > 1e-9])
    points = points[keep]
    cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    s = np.arange(0.0, cum[-1], step)
    return np.stack([np.interp(s, cum, points[:, 0]), np.interp(s, cum, points[:, 1])], -1)
