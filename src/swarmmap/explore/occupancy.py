"""Occupancy maps from laser scans (thesis chapter 7, sections 7.4-7.4.3).

One :class:`OccupancyMap` per robot (or per log): a grid over the domain stored in square tiles
allocated on first touch, so memory grows with the explored area, not with the domain. Each tile
holds the stored quantity and an observed mask, in a pool of arrays (:mod:`swarmmap.explore.tiles`)
that the maps of a swarm share. Two inverse sensor models (``[occupancy] model``):

* ``"thesis"``: the update rule u of Algorithm 4 with l_r and l_u of eqs. 7.10-7.12. P starts at 1
  ("unexplored") and is multiplied by u; it is stored as L = -ln P, so products are sums. A cell
  several beams of one scan touch takes the largest l over them (Algorithm 4's max).
* ``"log-odds"``: the Bayesian log-odds update with clamping (the OctoMap convention): a cell holding
  a beam's end gains ``l_occ``, one a beam passes through ``l_free``; in one scan a cell is updated
  once, occupied winning over free.

:func:`update` applies one scan, from the simulator's lidar or from a log, the same way. Each tile
carries a content id, fresh on every change, so that the consensus protocol
(:mod:`swarmmap.explore.consensus`) can skip tiles two maps share.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange

from ..grid import GridGeometry
from .config import OccupancyConfig
from .lidar import traversal_start, traversal_step
from .tiles import BLOCK, Tile, TilePool, read_window
from .tilestats import map_metrics


@njit(cache=True)
def beam_cells(gx0, gy0, dx, dy, x, y, ux, uy, length, out_iy, out_ix, out_s):
    """The cells a beam of ``length`` m from (x, y) along the unit (ux, uy) passes through, in order
    (Amanatides-Woo), with the distance from the sensor to each cell's centre; written to the out
    arrays. Returns their number (at most the arrays' length)."""
    ix, iy, step_x, step_y, t_x, t_y, dt_x, dt_y = traversal_start(gx0, gy0, dx, dy, x, y, ux, uy)
    n = 0
    while n < out_iy.shape[0]:
        cx = gx0 + (ix + 0.5) * dx
        cy = gy0 + (iy + 0.5) * dy
        out_iy[n] = iy
        out_ix[n] = ix
        out_s[n] = math.sqrt((cx - x) ** 2 + (cy - y) ** 2)
        n += 1
        t, ix, iy, t_x, t_y = traversal_step(ix, iy, step_x, step_y, t_x, t_y, dt_x, dt_y)
        if t > length:
            break
    return n


@njit(cache=True)
def _thesis_l(s, z, range_max, sigma, p_free, p_far, p_hit):
    ramp = (p_far - p_free) / range_max * s + p_free
    if z < range_max - sigma:
        return ramp if s < z - sigma else p_hit
    return ramp if s < range_max - sigma else p_far


def thesis_l(s: np.ndarray, z: float, *, range_max: float, sigma: float, p_free: float, p_far: float,
             p_hit: float) -> np.ndarray:
    """l of eqs. 7.10-7.12 for cells at distances ``s`` (m) from the sensor on a beam that measured ``z``:
    l_r (reflected) for z < s_max - sigma, else l_u."""
    return np.array([_thesis_l(float(v), float(z), range_max, sigma, p_free, p_far, p_hit)
                     for v in np.asarray(s, float).ravel()]).reshape(np.shape(s))


@njit(cache=True)
def _scan_window(gx0, gy0, dx, dy, ny, nx, x, y, th, angles, ranges, limits, sigma, thesis, p_free, p_far,
                 p_hit, iy0, ix0, win):
    """One scan's update of every cell it touches, combined over its beams, into ``win`` (a window of
    the grid whose cell (0, 0) is the grid's (iy0, ix0); set to -1 first, and -1 where untouched);
    beam a reaches at most ``limits[a]`` m, and a range at or above ``limits[a] - sigma`` is a
    no-return there: the thesis's l, p_hit in the cell that holds a hit's end (the largest over
    the beams, Algorithm 4's max), or for log-odds 1 where a beam
    ends on a hit and 0.5 where one passes (occupied wins over free). Returns the grid's rows and
    columns [y_lo, y_hi) x [x_lo, x_hi) that hold the touched cells (y_hi = y_lo where none is)."""
    win[:, :] = -1.0
    y_lo, y_hi, x_lo, x_hi = ny, 0, nx, 0
    cap = win.shape[0] + win.shape[1] + 4
    iy_b, ix_b, s_b = np.empty(cap, np.int64), np.empty(cap, np.int64), np.empty(cap)
    for a in range(angles.shape[0]):
        z = ranges[a]
        range_max = limits[a]
        k = beam_cells(gx0, gy0, dx, dy, x, y, math.cos(th + angles[a]), math.sin(th + angles[a]),
                       min(z, range_max), iy_b, ix_b, s_b)
        hit = z < range_max - sigma  # at or above: a no-return (with sigma 0, a range of exactly range_max)
        for c in range(k):
            iy, ix = iy_b[c], ix_b[c]
            wy, wx = iy - iy0, ix - ix0
            if iy < 0 or iy >= ny or ix < 0 or ix >= nx or wy < 0 or wx < 0 or wy >= win.shape[0] \
                    or wx >= win.shape[1]:
                continue
            if hit and c == k - 1:  # the cell holding the beam's end, wherever in it the end lies
                v = p_hit if thesis else 1.0
            else:
                v = _thesis_l(s_b[c], z, range_max, sigma, p_free, p_far, p_hit) if thesis else 0.5
            win[wy, wx] = max(win[wy, wx], v)
            y_lo, y_hi, x_lo, x_hi = min(y_lo, iy), max(y_hi, iy + 1), min(x_lo, ix), max(x_hi, ix + 1)
    return y_lo, max(y_hi, y_lo), x_lo, max(x_hi, x_lo)


@njit(cache=True, parallel=True)
def _scan_windows(gx0, gy0, dx, dy, ny, nx, poses, angles, ranges, limits, sigma, thesis, p_free, p_far, p_hit,
                  iy0, ix0, wins, boxes):
    """:func:`_scan_window` of scans i = 0.. (``poses[i]``, ``ranges[i]``) into ``wins[i]`` from the
    grid's (``iy0[i]``, ``ix0[i]``), their boxes into ``boxes[i]``, in parallel."""
    for i in prange(poses.shape[0]):
        boxes[i, 0], boxes[i, 1], boxes[i, 2], boxes[i, 3] = _scan_window(
            gx0, gy0, dx, dy, ny, nx, poses[i, 0], poses[i, 1], poses[i, 2], angles, ranges[i], limits, sigma,
            thesis, p_free, p_far, p_hit, iy0[i], ix0[i], wins[i])


_WINDOWS: dict = {}
"""update()'s scan windows by shape, reused from scan to scan."""


@dataclass(eq=False)
class OccupancyMap:
    """A robot's map over ``grid`` (the domain's cells at ``config.resolution_m``) in tiles
    (:class:`~swarmmap.explore.tiles.Tile`, keyed (ty, tx)), kept in ``pool``: its own, or one
    shared by the maps of a swarm (:meth:`swarm`)."""

    grid: GridGeometry
    config: OccupancyConfig
    pool: TilePool | None = None
    tiles: dict = field(default_factory=dict, init=False)

    def __post_init__(self):
        if self.pool is None:
            self.pool = TilePool(self.config.tile_cells, self.tile_shape(self.grid, self.config))
        self.index = self.pool.register()

    @staticmethod
    def tile_shape(grid: GridGeometry, config: OccupancyConfig) -> tuple[int, int]:
        """The (rows, columns) of tiles that cover ``grid``."""
        n = config.tile_cells
        return -(-grid.shape[0] // n), -(-grid.shape[1] // n)

    @classmethod
    def swarm(cls, grid: GridGeometry, config: OccupancyConfig, robots: int) -> tuple[OccupancyMap, ...]:
        """``robots`` empty maps sharing one pool, with room for every tile of every map up to
        1 GiB of capacity (pages are committed only where tiles are made; beyond it, the pool grows)."""
        shape = cls.tile_shape(grid, config)
        room = min(robots * shape[0] * shape[1], max(16, 2**30 // (9 * config.tile_cells ** 2)))
        pool = TilePool(config.tile_cells, shape, capacity=room)
        return tuple(cls(grid, config, pool) for _ in range(robots))

    @property
    def slots(self) -> np.ndarray:
        """Its slot of each tile in the pool (rows, columns of tiles), -1 where it has none."""
        return self.pool.table[self.index]

    @classmethod
    def over(cls, domain, config: OccupancyConfig) -> OccupancyMap:
        return cls(GridGeometry.covering(domain.origin_m, domain.size_m, config.resolution_m), config)

    def tile(self, ty: int, tx: int) -> Tile:
        t = self.tiles.get((ty, tx))
        if t is None:
            t = self.tiles[(ty, tx)] = Tile(self.pool, self.pool.add(self.index, ty, tx), (ty, tx))
        return t

    def dense(self) -> tuple[np.ndarray, np.ndarray]:
        """(stored values, observed) as full (ny, nx) arrays; untouched cells 0 and False."""
        ny, nx = self.grid.shape
        n = self.config.tile_cells
        vals = np.zeros((-(-ny // n) * n, -(-nx // n) * n))
        obs = np.zeros(vals.shape, bool)
        for (ty, tx), t in self.tiles.items():
            vals[ty * n:(ty + 1) * n, tx * n:(tx + 1) * n] = t.values
            obs[ty * n:(ty + 1) * n, tx * n:(tx + 1) * n] = t.observed
        return vals[:ny, :nx], obs[:ny, :nx]

    def window(self, iy0: int, ix0: int, height: int, width: int) -> tuple[GridGeometry, np.ndarray, np.ndarray]:
        """P over the cells [iy0, iy0 + height) x [ix0, ix0 + width) (which may reach off the map):
        (its grid, P (height, width), observed) with unobserved cells at 0.5 (unknown, not
        "unexplored" = 1) and cells off the map at 1 (the outer walls). For the information of a
        robot's beams."""
        p, seen = np.empty((height, width)), np.zeros((height, width), bool)
        read_window(self.pool.values, self.pool.observed, self.slots, iy0, ix0, *self.grid.shape,
                    self.config.model == "thesis", p, seen)
        dx, dy = self.grid.cell_m
        origin = (self.grid.origin_m[0] + ix0 * dx, self.grid.origin_m[1] + iy0 * dy)
        return GridGeometry(origin, (dx, dy), (height, width)), p, seen

    def occupancy(self) -> tuple[np.ndarray, np.ndarray]:
        """(P of occupancy (ny, nx), observed): exp(-L) for the thesis model (1 where unexplored),
        the logistic of the log-odds otherwise (0.5 where unobserved)."""
        vals, obs = self.dense()
        p = np.exp(-vals) if self.config.model == "thesis" else 1.0 / (1.0 + np.exp(-vals))
        return p, obs

    def census(self, p: np.ndarray, obs: np.ndarray, threshold: float) -> tuple[np.ndarray, dict]:
        """For this map's :meth:`occupancy` (``p``, ``obs``; passed in, as the caller draws them
        too): (the occupied cells (ny, nx): observed with P >= ``threshold``, and the map's counts:
        width, height (cells), origin_m, occupied_cells, free_cells, unknown_cells)."""
        return census(self.grid, p, obs, threshold)

    def metrics(self, free: np.ndarray, *, threshold: float) -> tuple[int, float, int, int]:
        """Its coverage of ``free``, entropy, observed and misclassified cells
        (:func:`~swarmmap.explore.tilestats.map_metrics`)."""
        return map_metrics(self, free, threshold=threshold)

    def memory_bytes(self) -> int:
        """The bytes its tiles hold (values and observed mask)."""
        n = self.config.tile_cells
        return len(self.tiles) * n * n * (8 + 1)


def scan_window(grid: GridGeometry, pose, angles: np.ndarray, ranges: np.ndarray, limits: np.ndarray, *,
                sigma: float = 0.0, config: OccupancyConfig) -> tuple[np.ndarray, int, int, tuple[int, int, int, int]]:
    """One scan's cells, each once however many beams touch it: (the window, the grid's (iy0, ix0)
    at its cell (0, 0), the grid's rows and columns (y_lo, y_hi, x_lo, x_hi) it touched). The window
    holds -1 where untouched, else the thesis's l (``config.model == "thesis"``) or 1 where a beam
    ends on a hit and 0.5 where one only passes. Beam a reaches at most ``limits[a]`` m, and a range
    at or above ``limits[a] - sigma`` is a no-return there. The window is reused by the next call."""
    x, y, th = (float(v) for v in pose)
    ny, nx = grid.shape
    dx, dy = grid.cell_m
    limits = np.asarray(limits, float)
    shape, reach = _window_shape(grid, limits)
    iy0, ix0 = math.floor((y - reach - grid.origin_m[1]) / dy), math.floor((x - reach - grid.origin_m[0]) / dx)
    win = _WINDOWS.get(shape)
    if win is None:
        win = _WINDOWS[shape] = np.empty(shape)  # reused: the kernel sets it to -1 first
    box = _scan_window(grid.origin_m[0], grid.origin_m[1], dx, dy, ny, nx, x, y, th, np.asarray(angles, float),
                       np.asarray(ranges, float), limits, float(sigma), config.model == "thesis", config.p_free,
                       config.p_far, config.p_hit, iy0, ix0, win)
    return win, iy0, ix0, box


def _window_shape(grid: GridGeometry, limits: np.ndarray) -> tuple[tuple[int, int], float]:
    """The scan window's shape (cells) for beams reaching ``limits`` (m), and its half side (m)."""
    dx, dy = grid.cell_m
    reach = (float(limits.max()) if limits.size else 0.0) + 2.0 * max(dx, dy)
    return (math.ceil(2 * reach / dy) + 2, math.ceil(2 * reach / dx) + 2), reach


def census(grid: GridGeometry, p: np.ndarray, obs: np.ndarray, threshold: float) -> tuple[np.ndarray, dict]:
    """(the occupied cells (ny, nx) of a map on ``grid``: observed with P >= ``threshold``, and its
    counts: width, height (cells), origin_m, occupied_cells, free_cells, unknown_cells)."""
    occupied = obs & (p >= threshold)
    ny, nx = grid.shape
    return occupied, {"width": nx, "height": ny, "origin_m": list(grid.origin_m),
                      "occupied_cells": int(occupied.sum()), "free_cells": int((obs & ~occupied).sum()),
                      "unknown_cells": int((~obs).sum())}


def update(m: OccupancyMap, pose, angles: np.ndarray, ranges: np.ndarray, *, range_max,
           sigma: float = 0.0) -> None:
    """Apply one scan: ``pose`` (x, y, theta) of the sensor, beam ``angles`` relative to theta (rad),
    measured ``ranges`` (m); a range at or above ``range_max - sigma`` is a no-return (l_u).
    ``range_max`` is one range for every beam or one per beam (m).

    The beams are traversed in a numba kernel into a window around the sensor (every cell within
    s_max), combined per cell there (:func:`scan_window`), and the window is added to the tiles it
    overlaps."""
    limits = np.ascontiguousarray(np.broadcast_to(np.asarray(range_max, float), np.shape(angles)))
    win, iy0, ix0, (y_lo, y_hi, x_lo, x_hi) = scan_window(m.grid, pose, angles, ranges, limits, sigma=sigma,
                                                         config=m.config)
    cfg, n = m.config, m.config.tile_cells
    touched = []  # one map's few tiles: a kernel call each costs less than setting up the batched one
    for ty in range(y_lo // n, (y_hi - 1) // n + 1 if y_hi > y_lo else 0):
        for tx in range(x_lo // n, (x_hi - 1) // n + 1 if x_hi > x_lo else 0):
            t = m.tile(ty, tx)
            _apply_window(t.values, t.observed, m.pool.dirty[t.slot], win, iy0, ix0, np.array([y_lo, y_hi, x_lo, x_hi]),
                          ty * n, tx * n, cfg.model == "thesis", cfg.l_occ, cfg.l_free, cfg.l_min, cfg.l_max)
            touched.append(t.slot)
    m.pool.touch(touched, blocks=False)


def _add_windows(maps, wins: np.ndarray, iy0: np.ndarray, ix0: np.ndarray, boxes: np.ndarray) -> None:
    """Add scan window i (:func:`scan_window`), whose cell (0, 0) is the grid's (iy0[i], ix0[i]), to
    the tiles of ``maps[i]`` that its touched cells ``boxes[i]`` = (y_lo, y_hi, x_lo, x_hi) overlap:
    the maps of one pool in one parallel kernel, one (window, tile) pair a task."""
    pool = maps[0].pool
    if any(m.pool is not pool for m in maps) or len(set(map(id, maps))) < len(maps):
        for i, m in enumerate(maps):  # maps of several pools, or one map twice: one after another
            _add_windows([m], wins[i:i + 1], iy0[i:i + 1], ix0[i:i + 1], boxes[i:i + 1])
        return
    cfg, n = maps[0].config, maps[0].config.tile_cells
    boxes = np.asarray(boxes, np.int64).reshape(-1, 4)
    some = boxes[:, 1] > boxes[:, 0]
    ty0, tx0 = boxes[:, 0] // n, boxes[:, 2] // n  # each box's tiles [ty0, ty1) x [tx0, tx1)
    ty1, tx1 = np.where(some, (boxes[:, 1] - 1) // n + 1, ty0), np.where(some, (boxes[:, 3] - 1) // n + 1, tx0)
    span_y, span_x = int((ty1 - ty0).max()), int((tx1 - tx0).max())
    dy, dx = np.divmod(np.arange(span_y * span_x), max(span_x, 1))
    ty, tx = ty0[:, None] + dy, tx0[:, None] + dx
    which, k = np.nonzero((ty < ty1[:, None]) & (tx < tx1[:, None]))  # robot-major, each box's tiles row by row
    ty, tx = ty[which, k], tx[which, k]
    owners = np.array([m.index for m in maps], np.int64)[which]
    slots = pool.table[owners, ty, tx]
    for i in np.flatnonzero(slots < 0).tolist():  # tiles touched for the first time, made in that order
        slots[i] = maps[which[i]].tile(int(ty[i]), int(tx[i])).slot
    if len(slots):
        _apply_windows(pool.values, pool.observed, pool.dirty, wins, np.asarray(iy0, np.int64),
                       np.asarray(ix0, np.int64), boxes, which, slots, pool.ty, pool.tx, cfg.model == "thesis",
                       cfg.l_occ, cfg.l_free, cfg.l_min, cfg.l_max)
        pool.touch(slots, blocks=False)


def update_scans(maps, poses: np.ndarray, angles: np.ndarray, ranges: np.ndarray, *, range_max: float,
                 sigma: float = 0.0):
    """:func:`update` of map i by the scan ``poses[i]``, ``ranges[i]`` (beams ``angles``) for every
    map at once, the same maps as one :func:`update` after another: the scans' windows are computed
    in one parallel kernel (each scan into its own window), then added to the maps' tiles in another. Returns
    the windows (robots, h, w), their cells (0, 0) in the grid (iy0, ix0: (robots,) each) and their
    touched boxes (robots, 4), as :func:`scan_window` gives them; None without maps."""
    if not maps:
        return None
    cfg, g = maps[0].config, maps[0].grid
    ny, nx = g.shape
    dx, dy = g.cell_m
    angles = np.ascontiguousarray(angles, float)
    limits = np.full(angles.shape, float(range_max))
    shape, reach = _window_shape(g, limits)
    poses = np.ascontiguousarray(poses, float).reshape(-1, 3)
    iy0 = np.floor((poses[:, 1] - reach - g.origin_m[1]) / dy).astype(np.int64)
    ix0 = np.floor((poses[:, 0] - reach - g.origin_m[0]) / dx).astype(np.int64)
    wins, boxes = np.empty((len(poses), *shape)), np.empty((len(poses), 4), np.int64)
    _scan_windows(g.origin_m[0], g.origin_m[1], dx, dy, ny, nx, poses, angles, np.ascontiguousarray(ranges, float),
                  limits, float(sigma), cfg.model == "thesis", cfg.p_free, cfg.p_far, cfg.p_hit, iy0, ix0, wins, boxes)
    _add_windows(maps, wins, iy0, ix0, boxes)
    return wins, iy0, ix0, boxes


@njit(cache=True)
def _apply_window(values, observed, dirty, win, iy0, ix0, box, cy0, cx0, thesis, l_occ, l_free, l_min, l_max):
    """Add the window's touched cells to the tile whose cell (0, 0) is the grid's (cy0, cx0): the
    thesis's -ln l (50 where l = 0) or the clamped log-odds step; mark them observed, and the tile's
    blocks (``dirty``, :data:`~swarmmap.explore.tiles.BLOCK` cells a side) that the touched cells'
    ``box`` (y_lo, y_hi, x_lo, x_hi) of the grid overlaps; only cells in the box are read (it lies
    in the window and in the grid)."""
    n = values.shape[0]
    a0, a1 = max(box[0] - cy0, 0), min(box[1] - cy0, n)  # the touched cells' box in the tile
    b0, b1 = max(box[2] - cx0, 0), min(box[3] - cx0, n)
    for a in range(a0, a1):
        wy = cy0 + a - iy0
        for b in range(b0, b1):
            v = win[wy, cx0 + b - ix0]
            if v < 0:
                continue
            if thesis:
                values[a, b] += -math.log(v) if v > 0 else 50.0
            else:
                values[a, b] = min(l_max, max(l_min, values[a, b] + (l_occ if v == 1.0 else l_free)))
            observed[a, b] = True
    if a0 < a1 and b0 < b1:
        dirty[a0 // BLOCK:(a1 - 1) // BLOCK + 1, b0 // BLOCK:(b1 - 1) // BLOCK + 1] = True


@njit(cache=True, parallel=True)
def _apply_windows(values, observed, dirty, wins, iy0, ix0, boxes, which, slots, ty, tx, thesis, l_occ, l_free, l_min,
                   l_max):
    """:func:`_apply_window` of window ``which[k]`` to the pool's tile ``slots[k]`` (tile ``ty``,
    ``tx`` of the grid), k = 0.. in parallel (the slots are distinct)."""
    n = values.shape[1]
    for k in prange(slots.shape[0]):
        s, i = slots[k], which[k]
        _apply_window(values[s], observed[s], dirty[s], wins[i], iy0[i], ix0[i], boxes[i], ty[s] * n, tx[s] * n, thesis,
                      l_occ, l_free, l_min, l_max)
