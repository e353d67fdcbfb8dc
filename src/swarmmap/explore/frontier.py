"""The frontier baseline (Yamauchi 1997, "A frontier-based approach to autonomous exploration"; the
multi-robot baseline explore_lite implements): each robot drives to the nearest reachable frontier
of its own map, a known-free cell next to an unobserved one.

:func:`nearest_frontier` is a breadth-first search over the robot's known-free cells (8-connected,
no corner cutting between two blocked cells) that stops at the first frontier it reaches, so it
costs only the area nearer than that frontier; scipy.sparse.csgraph would need the whole grid's
graph built for every query, which is why the search is written here (a numba kernel).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..grid import GridGeometry
from .occupancy import OccupancyMap


@njit(cache=True)
def drivable_at(ok, free, wall, y, x, inflate, sy, sx):
    """Whether a robot at (sy, sx) plans through cell (y, x): ``free`` there and no ``wall`` cell
    within ``inflate`` cells (Chebyshev), or the start cell itself. Asked as a search reaches a
    cell and kept in ``ok`` (ny * nx int8, -1 not yet asked), so that a search that stops early
    never inflates the whole map."""
    ny, nx = free.shape
    c = y * nx + x
    if ok[c] < 0:
        ok[c] = 1 if free[y, x] or (y == sy and x == sx) else 0
        if ok[c] == 1 and not (y == sy and x == sx):
            for yy in range(max(y - inflate, 0), min(y + inflate + 1, ny)):
                for xx in range(max(x - inflate, 0), min(x + inflate + 1, nx)):
                    if wall[yy, xx]:
                        ok[c] = 0
    return ok[c] == 1


@njit(cache=True)
def flood(free, wall, inflate, frontier, sy, sx, stop):
    """Breadth-first search from (sy, sx) over the cells :func:`drivable_at` allows (8-connected, no
    corner cutting): (parent (ny * nx), steps (ny * nx), -1 where unreached, and the first
    ``frontier`` cell reached other than the start as a flat index, -1 if none). ``stop``: end the
    search there (the nearest frontier); otherwise flood the whole reachable area."""
    ny, nx = free.shape
    parent = np.full(ny * nx, -1, np.int64)
    steps = np.full(ny * nx, -1, np.int64)
    ok = np.full(ny * nx, -1, np.int8)  # drivable_at's answers
    queue = np.empty(ny * nx, np.int64)
    start = sy * nx + sx
    parent[start], steps[start], queue[0] = start, 0, start
    head, tail, found = 0, 1, -1
    while head < tail:
        c = queue[head]
        head += 1
        cy, cx = c // nx, c % nx
        if c != start and frontier[cy, cx] and found < 0:
            found = c
            if stop:
                break
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                if dy == 0 and dx == 0:
                    continue
                y, x = cy + dy, cx + dx
                if y < 0 or y >= ny or x < 0 or x >= nx or parent[y * nx + x] >= 0:
                    continue
                if not drivable_at(ok, free, wall, y, x, inflate, sy, sx):
                    continue
                if dy != 0 and dx != 0 and not (drivable_at(ok, free, wall, cy, x, inflate, sy, sx)
                                                and drivable_at(ok, free, wall, y, cx, inflate, sy, sx)):
                    continue  # no corner cutting
                parent[y * nx + x] = c
                steps[y * nx + x] = steps[c] + 1
                queue[tail] = y * nx + x
                tail += 1
    return parent, steps, found


def path_to(parent: np.ndarray, goal: int, nx: int) -> np.ndarray:
    """The cells (k, 2) [iy, ix] from a :func:`flood`'s start to ``goal`` (a flat index it reached)."""
    cells = [goal]
    while parent[cells[-1]] != cells[-1]:
        cells.append(int(parent[cells[-1]]))
    flat = np.array(cells[::-1], np.int64)
    return np.column_stack([flat // nx, flat % nx])


def frontier_cells(p: np.ndarray, observed: np.ndarray, *, free_below: float) -> np.ndarray:
    """Frontier cells (ny, nx) bool: observed cells with P < ``free_below`` that have an unobserved
    4-neighbour (cells off the map are walls, not unknown)."""
    free = observed & (p < free_below)
    unknown = np.pad(~observed, 1, constant_values=False)
    near = unknown[:-2, 1:-1] | unknown[2:, 1:-1] | unknown[1:-1, :-2] | unknown[1:-1, 2:]
    return free & near


def search(p: np.ndarray, observed: np.ndarray, start: tuple[int, int], *, free_below: float,
           exclude: np.ndarray | None = None, blocked: np.ndarray | None = None, inflate: int = 1,
           stop: bool = True):
    """A :func:`flood` of a robot's map from ``start``: (parent, steps and the first goal reached as
    :func:`flood` gives them, the goal cells: the frontier cells not in ``exclude`` and not the
    start, and every frontier cell, both (ny, nx) bool). The robot drives through known-free cells
    not ``blocked`` (where it bumped into something) and not within ``inflate`` cells of a
    known-occupied one (a cell that holds an obstacle's edge can read free); the start cell counts as
    free (the robot stands there). ``stop``: end at the nearest goal."""
    free = observed & (p < free_below)
    if blocked is not None:
        free &= ~blocked
    frontier = frontier_cells(p, observed, free_below=free_below)
    goals = frontier & ~exclude if exclude is not None else frontier.copy()
    goals[start] = False
    parent, steps, found = flood(free, observed & ~free, int(inflate), goals, int(start[0]), int(start[1]), stop)
    return parent, steps, found, goals, frontier


def nearest_frontier(p: np.ndarray, observed: np.ndarray, start: tuple[int, int], *, free_below: float,
                     exclude: np.ndarray | None = None, blocked: np.ndarray | None = None,
                     inflate: int = 1) -> np.ndarray:
    """The cells (k, 2) [iy, ix] of a shortest 8-connected path from ``start`` over the cells
    :func:`search` drives through to the nearest frontier not in ``exclude`` (ny, nx) bool, avoiding
    the ``blocked`` cells; empty where none is reachable."""
    parent, _, goal, _, _ = search(p, observed, start, free_below=free_below, exclude=exclude, blocked=blocked,
                                   inflate=inflate)
    return path_to(parent, goal, p.shape[1]) if goal >= 0 else np.zeros((0, 2), np.int64)


class NearestFrontier:
    """``frontier-nearest`` (``frontier``), the baseline strategy
    (:class:`swarmmap.explore.strategy.Strategy`): per robot the path to its goal (world waypoints),
    the goal cell, the cells it bumped into (a contact sensor: never planned through again), the
    goals it gave up (blacklisted, 0.25 m round: bumped into three times, or reached and still a
    frontier, its unknown cells hidden from there) and whether it has no
    frontier left (then it stands still; every second it looks again, as exchanges may bring new
    frontiers). A robot re-plans on arrival, when its goal is no longer a frontier of its map
    (checked every second) and when it is blocked."""

    def __init__(self, first_steps: np.ndarray, *, exploration, occupancy, grid: GridGeometry, **_):
        self.n = n = len(first_steps)  # the Lévy lengths every strategy draws first; unused here
        self.grid, self.free_below = grid, occupancy.free_below
        self.every = max(1, int(round(1.0 / exploration.dt_s)))  # steps a second
        self.paths: list = [np.zeros((0, 2))] * n
        self.goals: list = [None] * n
        self.black: list = [np.zeros(grid.shape, bool) for _ in range(n)]  # the given-up goals' discs
        self.bumped: list = [np.zeros(grid.shape, bool) for _ in range(n)]
        self.bumps = np.zeros(n, int)  # bumps on the way to the current goal
        self.stuck = np.zeros(n, bool)
        self.pending = np.ones(n, bool)
        self.r = int(np.ceil(0.25 / min(grid.cell_m)))  # the blacklist's disc, in cells
        yy, xx = np.mgrid[-self.r:self.r + 1, -self.r:self.r + 1]
        self.disc = yy ** 2 + xx ** 2 <= self.r ** 2

    def _route(self, i: int, p: np.ndarray, obs: np.ndarray, start: tuple[int, int], *, inflate: int) -> np.ndarray:
        """Robot i's path (k, 2) cells to its next goal; the one place the frontier strategies differ."""
        return nearest_frontier(p, obs, start, free_below=self.free_below, exclude=self.black[i],
                                blocked=self.bumped[i], inflate=inflate)

    def _plan(self, i: int, m: OccupancyMap, xy) -> None:
        p, obs = m.occupancy()
        iy, ix, _ = self.grid.to_index(np.asarray(xy).reshape(1, 2), outside="mask")
        start = (int(iy[0]), int(ix[0]))
        cells = self._route(i, p, obs, start, inflate=1)
        if not len(cells):  # hemmed in by the one-cell margin (the robot stands by a wall): without it
            cells = self._route(i, p, obs, start, inflate=0)
        if self.goals[i] is None or not len(cells) or tuple(cells[-1]) != self.goals[i]:
            self.bumps[i] = 0
        self.stuck[i] = len(cells) == 0
        self.goals[i] = tuple(cells[-1]) if len(cells) else None
        self.paths[i] = self.grid.to_world(cells[1:, 0], cells[1:, 1]).reshape(-1, 2) if len(cells) else np.zeros((0, 2))
        self.pending[i] = False

    def replan(self, k: int, maps, xy) -> None:
        self.xy = xy  # where every robot is, for the strategies that coordinate
        for i, m in enumerate(maps):
            if k % self.every == 0 and not self.pending[i]:
                self.pending[i] = self.stuck[i] or (self.goals[i] is not None and not self._still_frontier(m, *self.goals[i]))
            arrived = len(self.paths[i]) == 0 and not self.stuck[i]
            if arrived and self.goals[i] is not None and self._still_frontier(m, *self.goals[i]):
                self._give_up(i)  # seen from up close and still a frontier: its unknown cells cannot be seen
            if self.pending[i] or arrived:
                self._plan(i, m, xy[i])

    def _still_frontier(self, m: OccupancyMap, gy: int, gx: int) -> bool:
        _, p, obs = m.window(gy - 1, gx - 1, 3, 3)
        inside = np.ones((3, 3), bool)
        ny, nx = m.grid.shape
        inside[[gy - 1 < 0, False, gy + 1 >= ny], :] = False
        inside[:, [gx - 1 < 0, False, gx + 1 >= nx]] = False
        unknown = ~obs & inside
        return bool(obs[1, 1] and p[1, 1] < self.free_below
                    and (unknown[0, 1] or unknown[2, 1] or unknown[1, 0] or unknown[1, 2]))

    def steer(self, k: int, maps, xy, heading, step):
        self.replan(k, maps, xy)
        heading, step = heading.copy(), step.copy()
        for i, path in enumerate(self.paths):
            while len(path) and np.hypot(*(path[0] - xy[i])) < 1e-6:
                path = path[1:]
            self.paths[i] = path
            if not len(path):
                step[i] = 0.0
                continue
            d = path[0] - xy[i]
            heading[i] = np.arctan2(d[1], d[0])
            step[i] = min(step[i], float(np.hypot(*d)))
        return heading, step

    def movable(self) -> np.ndarray:
        return np.ones(self.n, bool)

    def moved(self, maps, xy, tried, ok, step, heading, rng) -> None:
        """After a step: robots not ``ok`` and not standing still were blocked on the way to
        ``tried`` (n, 2) m."""
        ok = ok | (step == 0)
        for i in np.flatnonzero(~ok):
            iy, ix, _ = self.grid.to_index(tried[i].reshape(1, 2), outside="mask")
            self.bumped[i][iy[0], ix[0]] = True
            self.bumps[i] += 1
            if self.bumps[i] >= 3 and self.goals[i] is not None:
                self._give_up(i)
            self.pending[i] = True

    def _give_up(self, i: int) -> None:
        """Blacklist robot i's goal and the disc of 0.25 m round it."""
        r, disc = self.r, self.disc
        ny, nx = self.grid.shape
        gy, gx = self.goals[i]
        y0, x0 = max(gy - r, 0), max(gx - r, 0)
        self.black[i][y0:gy + r + 1, x0:gx + r + 1] |= disc[y0 - gy + r:min(gy + r + 1, ny) - gy + r,
                                                              x0 - gx + r:min(gx + r + 1, nx) - gx + r]
