"""The frontier baseline (Yamauchi 1997, "A frontier-based approach to autonomous exploration"; the
multi-robot baseline explore_lite implements): each robot drives to the nearest reachable frontier
of its own map, a known-free cell next to an unobserved one.

The search (:class:`Flood`) is a breadth-first search over the robot's known-free cells
(8-connected, no corner cutting between two blocked cells) that stops at the first frontier it
reaches, so it costs only the area nearer than that frontier; its arrays are reused from search to
search without clearing. scipy.sparse.csgraph would need the whole grid's graph built for every
query, which is why the search is written here (a numba kernel). The robot's map is read as
:class:`FrontierMasks`, kept up to date over the tiles that changed since the last plan.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy import ndimage

from ..grid import GridGeometry
from .occupancy import OccupancyMap


def clearance(free: np.ndarray, observed: np.ndarray, blocked: np.ndarray | None = None, *,
              inflate: int) -> np.ndarray:
    """The cells (ny, nx) bool a robot plans through, the cell it stands on aside (that one always
    counts): known-``free``, not ``blocked`` (where it bumped into something) and no wall (an
    ``observed`` cell not free, or a blocked one) within ``inflate`` cells (Chebyshev; cells off the
    map are not walls), since a cell that holds an obstacle's edge can read free. Over the whole
    map; the strategies keep it up to date tile by tile instead (:class:`FrontierMasks` ``clear``
    and each robot's bumps)."""
    wall = observed & ~free
    if blocked is not None:
        wall |= blocked
    if inflate > 0:
        wall = ndimage.binary_dilation(wall, np.ones((2 * inflate + 1,) * 2, bool))
    return free & ~wall


@njit(cache=True)
def _flood(drive, avoid, frontier, exclude, sy, sx, stop, parent, steps, seen, queue, hits,
           gen, score, others, radius, beta, step_m, range_m, label, gain, key, order):
    """Breadth-first search from (sy, sx) over the ``drive`` cells not in ``avoid`` (and the start
    cell; 8-connected, no corner cutting between two cells it cannot drive), in the workspace
    arrays (ny * nx each; a cell is reached in this search where ``seen`` holds ``gen``, and only
    there do ``parent`` and ``steps`` hold its values). Goals are the ``frontier`` cells not in
    ``exclude`` and not the start. Returns (the first goal reached as a flat index, -1 if none; the
    number of goals reached, written to ``hits`` in the order they were reached). ``stop``: end at the first goal (the nearest frontier); otherwise flood the whole
    reachable area.

    ``score`` 1 or 2: return instead the goal of largest G - beta V over the goals reached, V =
    steps x ``step_m`` / ``range_m``:

    1. G = U of :func:`~swarmmap.explore.coordinated.coordinated_goal` from the goal cells
       ``others`` (k, 2) and ``radius`` (cells); the smallest flat index among equals.
    2. G = ``gain[label[c]]``, a gain per group of goal cells, each group scored at the first of its
       cells the search reaches; the smallest ``key`` of the group among equals.

    No goal not yet reached is worth more than ``top`` (1 for U; in 2 the largest gain of a group
    not yet reached, ``order`` listing the groups by decreasing gain), so no cell farther than V
    scores above top - beta V: the search ends once that is below the best score so far, with the
    choice of a whole flood. ``label`` is read at frontier cells only; in 2, a group's ``key`` is
    made negative once scored."""
    ny, nx = drive.shape
    start = sy * nx + sx
    parent[start], steps[start], seen[start], queue[0] = start, 0, gen, start
    head, tail, found, n_hits, best, best_key, top, p = 0, 1, -1, 0, -math.inf, 0, 1.0, 0
    if score == 2:
        top = gain[order[0]] if order.shape[0] else -math.inf
    while head < tail:
        c = queue[head]
        head += 1
        cy, cx = c // nx, c % nx
        if score and found >= 0 and top - beta * (steps[c] * step_m) / range_m < best:
            break
        if c != start and frontier[cy, cx] and not exclude[cy, cx]:
            hits[n_hits] = c
            n_hits += 1
            if score == 1:
                u = 1.0
                for j in range(others.shape[0]):
                    u -= max(0.0, 1.0 - math.hypot(cy - others[j, 0], cx - others[j, 1]) / radius)
                v = u - beta * (steps[c] * step_m) / range_m
                if v > best or (v == best and c < found):
                    best, found = v, c
            elif score == 2:
                g = label[c]
                if key[g] >= 0:  # the group's first cell reached
                    v = gain[g] - beta * (steps[c] * step_m) / range_m
                    if v > best or (v == best and key[g] < best_key):
                        best, found, best_key = v, c, key[g]
                    key[g] = -1 - key[g]
                    while p < order.shape[0] and key[order[p]] < 0:
                        p += 1
                    top = gain[order[p]] if p < order.shape[0] else -math.inf
            elif found < 0:
                found = c
                if stop:
                    break
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                if dy == 0 and dx == 0:
                    continue
                y, x = cy + dy, cx + dx
                if y < 0 or y >= ny or x < 0 or x >= nx or seen[y * nx + x] == gen:
                    continue
                if not _drivable(drive, avoid, y, x, sy, sx):
                    continue
                if dy != 0 and dx != 0 and not (_drivable(drive, avoid, cy, x, sy, sx)
                                                and _drivable(drive, avoid, y, cx, sy, sx)):
                    continue  # no corner cutting
                parent[y * nx + x], steps[y * nx + x], seen[y * nx + x] = c, steps[c] + 1, gen
                queue[tail] = y * nx + x
                tail += 1
    return found, n_hits


@njit(cache=True, inline="always")
def _drivable(drive, avoid, y, x, sy, sx):
    """Whether the search from (sy, sx) may enter cell (y, x): the start, or a drive cell not avoided."""
    return (y == sy and x == sx) or (drive[y, x] and not avoid[y, x])


class Flood:
    """The workspace of :func:`_flood` on an (ny, nx) grid, reused by every search of a run: its
    arrays are never cleared, a search's cells being told apart by a generation number, so that a
    search costs the area it reaches, not the map. ``parent`` and ``steps`` (ny * nx) of the last
    search are valid at its reached cells only."""

    def __init__(self, shape: tuple[int, int]):
        size = shape[0] * shape[1]
        self.shape = shape
        self.parent, self.steps, self.queue, self.hits = (np.empty(size, np.int64) for _ in range(4))
        self.seen = np.zeros(size, np.int32)
        self.gen = 0

    def __call__(self, drive, frontier, start, *, exclude=None, avoid=None, stop: bool = True,
                 score: dict | None = None) -> tuple[int, np.ndarray]:
        """Search from ``start`` (iy, ix) through the cells the robot plans through: ``drive`` (ny, nx)
        bool (as :func:`clearance` gives them) and not ``avoid``, the start cell always (the robot
        stands there). Returns (the nearest goal, a flat index or -1; every goal reached, flat indices
        in increasing order), the goals being the ``frontier`` cells not in ``exclude`` and not the
        start. ``stop``: end at the nearest goal. ``score``: return the goal of largest G - beta V
        instead (see :func:`_flood`): ``dict(beta=, step_m=, range_m=)`` with ``others`` (k, 2) and
        ``radius`` for Burgard's U, or with ``label`` (ny * nx), ``gain`` and ``key`` (per group) for
        a gain per group."""
        self.gen += 1
        if self.gen >= np.iinfo(np.int32).max:  # after 2e9 searches: start the stamps afresh
            self.seen[:], self.gen = 0, 1
        found, n = _flood(drive, avoid if avoid is not None else np.zeros_like(drive), frontier,
                          exclude if exclude is not None else np.zeros_like(drive), int(start[0]), int(start[1]), stop,
                          self.parent, self.steps, self.seen, self.queue, self.hits, self.gen, *_scoring(score))
        return found, np.sort(self.hits[:n])

    def path_to(self, goal: int) -> np.ndarray:
        """The cells (k, 2) [iy, ix] from the last search's start to ``goal`` (a flat index it reached)."""
        flat = _walk_back(self.parent, goal)
        return np.column_stack([flat // self.shape[1], flat % self.shape[1]])


@njit(cache=True)
def _walk_back(parent, goal):
    """The flat cells from the search's start (its own parent) to ``goal``, following ``parent``."""
    out = [goal]
    while parent[out[-1]] != out[-1]:
        out.append(parent[out[-1]])
    return np.array(out[::-1])


def _scoring(score: dict | None) -> tuple:
    """:func:`_flood`'s arguments from score on: mode, others, radius, beta, step_m, range_m, label,
    gain, key, order."""
    score = score or {}
    groups = "gain" in score
    none_i, none_f = np.zeros(0, np.int64), np.zeros(0)
    return ((2 if groups else 1) if score else 0, np.asarray(score.get("others", np.zeros((0, 2))), float),
            float(score.get("radius", 1.0)), float(score.get("beta", 0.0)), float(score.get("step_m", 0.0)),
            float(score.get("range_m", 1.0)), score.get("label", np.zeros(0, np.int32)),
            score.get("gain", none_f), score.get("key", none_i),
            np.argsort(-score["gain"], kind="stable") if groups else none_i)


def frontier_cells(p: np.ndarray, observed: np.ndarray, *, free_below: float) -> np.ndarray:
    """Frontier cells (ny, nx) bool: observed cells with P < ``free_below`` that have an unobserved
    4-neighbour (cells off the map are walls, not unknown)."""
    free = observed & (p < free_below)
    unknown = np.pad(~observed, 1, constant_values=False)
    near = unknown[:-2, 1:-1] | unknown[2:, 1:-1] | unknown[1:-1, :-2] | unknown[1:-1, 2:]
    return free & near


@njit(cache=True)
def _frontier_box(free, observed, frontier, clear, y0, y1, x0, x1):
    """:func:`frontier_cells` and :func:`clearance` (one cell, no bumps) of the cells
    [y0, y1) x [x0, x1), written to ``frontier`` and ``clear``."""
    ny, nx = free.shape
    wall = np.zeros(x1 - x0 + 2, np.bool_)  # per row: a wall in the column x - 1 + x0 within a row of it
    for y in range(y0, y1):
        for x in range(x0 - 1, x1 + 1):
            wall[x - x0 + 1] = False
            if 0 <= x < nx:
                for yy in range(max(y - 1, 0), min(y + 2, ny)):
                    if observed[yy, x] and not free[yy, x]:
                        wall[x - x0 + 1] = True
        for x in range(x0, x1):
            frontier[y, x] = free[y, x] and (
                (y > 0 and not observed[y - 1, x]) or (y < ny - 1 and not observed[y + 1, x])
                or (x > 0 and not observed[y, x - 1]) or (x < nx - 1 and not observed[y, x + 1]))
            clear[y, x] = free[y, x] and not (wall[x - x0] or wall[x - x0 + 1] or wall[x - x0 + 2])


@njit(cache=True)
def _read_tile(values, observed, thesis, free_below, obs_out, free_out, y0, x0):
    """A tile whose cell (0, 0) is the grid's (y0, x0) into the masks: observed, and free where
    observed with P < ``free_below`` (P as :meth:`OccupancyMap.occupancy` gives it; for the
    thesis's model compared as -ln P against -ln free_below, without an exp per cell). Returns the
    box [ya, yb) x [xa, xb) of the cells whose masks changed (ya >= yb if none did)."""
    h, w = min(values.shape[0], obs_out.shape[0] - y0), min(values.shape[1], obs_out.shape[1] - x0)
    above = -math.log(free_below)  # thesis: P = exp(-L) < free_below where L > -ln free_below, no exp a cell
    ya, yb, xa, xb = y0 + h, y0, x0 + w, x0
    for a in range(h):
        for b in range(w):
            o = observed[a, b]
            if thesis:
                f = o and values[a, b] > above
            else:
                f = o and 1.0 / (1.0 + math.exp(-values[a, b])) < free_below
            y, x = y0 + a, x0 + b
            if o != obs_out[y, x] or f != free_out[y, x]:
                obs_out[y, x], free_out[y, x] = o, f
                ya, yb, xa, xb = min(ya, y), max(yb, y + 1), min(xa, x), max(xb, x + 1)
    return ya, yb, xa, xb


class FrontierMasks:
    """A robot's map as dense masks, kept up to date tile by tile: ``observed``, ``free`` (observed
    with P < ``free_below``), ``frontier`` (:func:`frontier_cells`) and ``clear`` (:func:`clearance`
    with a one-cell margin, bumps aside), all (ny, nx) bool. :meth:`sync` reads only the tiles whose
    contents changed since it last ran (their content ids) and recomputes the frontier and clear
    cells round the cells whose masks changed (a box one cell wider than theirs, which may reach
    into the next tile), instead of the whole map per plan."""

    def __init__(self, shape: tuple[int, int], *, free_below: float):
        self.observed, self.free, self.frontier, self.clear = (np.zeros(shape, bool) for _ in range(4))
        self.free_below = free_below
        self.synced: dict = {}  # tile key -> the content id last read

    def sync(self, m: OccupancyMap, keys=None) -> None:
        """Read the tiles of ``m`` that changed, or of those only the ones among ``keys`` (tile
        keys): the masks stay consistent, each cell's frontier bit following the masks round it."""
        n, (ny, nx) = m.config.tile_cells, self.observed.shape
        thesis = m.config.model == "thesis"
        boxes = []
        tiles = m.tiles.items() if keys is None else ((k, m.tiles[k]) for k in keys if k in m.tiles)
        for key, t in tiles:
            if self.synced.get(key) == t.content:
                continue
            self.synced[key] = t.content
            y0, x0 = key[0] * n, key[1] * n
            ya, yb, xa, xb = _read_tile(t.values, t.observed, thesis, self.free_below, self.observed, self.free,
                                        y0, x0)
            if ya < yb:
                boxes.append((max(ya - 1, 0), min(yb + 1, ny), max(xa - 1, 0), min(xb + 1, nx)))
        for box in boxes:
            _frontier_box(self.free, self.observed, self.frontier, self.clear, *box)


def nearest_frontier(p: np.ndarray, observed: np.ndarray, start: tuple[int, int], *, free_below: float,
                     exclude: np.ndarray | None = None, blocked: np.ndarray | None = None,
                     inflate: int = 1) -> np.ndarray:
    """The cells (k, 2) [iy, ix] of a shortest 8-connected path from ``start`` over the cells
    :class:`Flood` drives through to the nearest frontier (:func:`frontier_cells`) not in
    ``exclude`` (ny, nx) bool, avoiding the ``blocked`` cells; empty where none is reachable. For one
    map held as dense arrays (the strategies keep :class:`FrontierMasks` and one :class:`Flood`)."""
    flood, free = Flood(p.shape), observed & (p < free_below)
    goal, _ = flood(clearance(free, observed, blocked, inflate=inflate),
                    frontier_cells(p, observed, free_below=free_below), start, exclude=exclude)
    return flood.path_to(goal) if goal >= 0 else np.zeros((0, 2), np.int64)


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
        self.near_bumped: list = [np.zeros(grid.shape, bool) for _ in range(n)]  # bumped, one cell round
        self.bumps = np.zeros(n, int)  # bumps on the way to the current goal
        self.stuck = np.zeros(n, bool)
        self.pending = np.ones(n, bool)
        self.r = int(np.ceil(0.25 / min(grid.cell_m)))  # the blacklist's disc, in cells
        yy, xx = np.mgrid[-self.r:self.r + 1, -self.r:self.r + 1]
        self.disc = yy ** 2 + xx ** 2 <= self.r ** 2
        self.masks = [FrontierMasks(grid.shape, free_below=self.free_below) for _ in range(n)]
        self.flood = Flood(grid.shape)  # one workspace: each search's result is used before the next

    def _cell(self, xy) -> tuple[int, int]:
        """The map cell (iy, ix) of the point ``xy`` (m), clipped to the map (as ``to_index`` clips)."""
        (ny, nx), (dx, dy), (x0, y0) = self.grid.shape, self.grid.cell_m, self.grid.origin_m
        return (min(max(math.floor((float(xy[1]) - y0) / dy), 0), ny - 1),
                min(max(math.floor((float(xy[0]) - x0) / dx), 0), nx - 1))

    def _search(self, i: int, start: tuple[int, int], *, inflate: int, stop: bool, score=None):
        """Robot i's :class:`Flood` from ``start`` over its synced masks, its blacklist and bumps."""
        k = self.masks[i]
        drive, avoid = (k.clear, self.near_bumped[i]) if inflate else (k.free, self.bumped[i])
        return self.flood(drive, k.frontier, start, exclude=self.black[i], avoid=avoid, stop=stop, score=score)

    def _route(self, i: int, start: tuple[int, int], *, inflate: int) -> np.ndarray:
        """Robot i's path (k, 2) cells to its next goal; the one place the frontier strategies differ."""
        goal, _ = self._search(i, start, inflate=inflate, stop=True)
        return self.flood.path_to(goal) if goal >= 0 else np.zeros((0, 2), np.int64)

    def _plan(self, i: int, m: OccupancyMap, xy) -> None:
        self.masks[i].sync(m)
        start = self._cell(xy)
        cells = self._route(i, start, inflate=1)
        if not len(cells):  # hemmed in by the one-cell margin (the robot stands by a wall): without it
            cells = self._route(i, start, inflate=0)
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
                self.pending[i] = self.stuck[i] or (self.goals[i] is not None and not self._still_frontier(i, m))
            arrived = len(self.paths[i]) == 0 and not self.stuck[i]
            if arrived and self.goals[i] is not None and self._still_frontier(i, m):
                self._give_up(i)  # seen from up close and still a frontier: its unknown cells cannot be seen
            if self.pending[i] or arrived:
                self._plan(i, m, xy[i])

    def _still_frontier(self, i: int, m: OccupancyMap) -> bool:
        """Whether robot i's goal is still a frontier cell of its map ``m``: the tiles of the goal
        and its 4-neighbours synced."""
        (gy, gx), n = self.goals[i], m.config.tile_cells
        self.masks[i].sync(m, {((gy + dy) // n, (gx + dx) // n) for dy, dx in ((0, 0), (-1, 0), (1, 0), (0, -1), (0, 1))})
        return bool(self.masks[i].frontier[gy, gx])

    def steer(self, k: int, maps, xy, heading, step):
        self.replan(k, maps, xy)
        heading, step = heading.copy(), step.copy()
        for i, path in enumerate(self.paths):  # per robot in floats: numpy calls on rows would dominate
            x, y = float(xy[i, 0]), float(xy[i, 1])
            k = 0
            while k < len(path) and math.hypot(path[k, 0] - x, path[k, 1] - y) < 1e-6:
                k += 1
            if k:
                self.paths[i] = path = path[k:]
            if not len(path):
                step[i] = 0.0
                continue
            dx, dy = path[0, 0] - x, path[0, 1] - y
            heading[i] = math.atan2(dy, dx)
            step[i] = min(step[i], float(np.hypot(dx, dy)))  # numpy's hypot, as the runs always took
        return heading, step

    def movable(self) -> np.ndarray:
        return np.ones(self.n, bool)

    def moved(self, maps, xy, tried, ok, step, heading, rng) -> None:
        """After a step: robots not ``ok`` and not standing still were blocked on the way to
        ``tried`` (n, 2) m."""
        ok = ok | (step == 0)
        for i in np.flatnonzero(~ok):
            y, x = self._cell(tried[i])
            self.bumped[i][y, x] = True
            self.near_bumped[i][max(y - 1, 0):y + 2, max(x - 1, 0):x + 2] = True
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
