"""Exploration with lidar scans and consensus map sharing (thesis chapter 7).

:func:`explore` advances a swarm of point robots with exact localization (the chapter-7
assumption) under one of three strategies (``[exploration] strategy``):

* ``levy``: Lévy walks (eq. 7.2), each step a uniform heading and a length
  l = l_min u^(-1/(alpha-1)), capped at ``levy_max_m`` (with alpha = 1.5 the lengths have an
  infinite mean), walked at constant speed and ended early where the next move would enter an
  obstacle or leave the domain;
* ``mi-levy``: the same steps in the heading of the most information (eqs. 7.5-7.9,
  :mod:`swarmmap.explore.information`);
* ``frontier``: to the nearest frontier of the robot's own map (:mod:`swarmmap.explore.frontier`).

Every scan period each robot scans (:mod:`swarmmap.explore.lidar`) and, every exchange period, robots
within broadcast range are paired (:func:`swarmmap.explore.consensus.random_matching`) and average their
maps before they add their own scans (eq. 7.13: averaging first, then the robot's own scan). It
records, every ``record_every_s``, each robot's coverage (its observed cells of the reachable free
space over all of them), the swarm's union coverage, each robot's map entropy (eq. 7.1 with its
minus sign, in bits, unobserved cells at p = 0.5) and misclassified share of its observed cells,
and returns a frozen :class:`Exploration`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numba import njit

from ..config import at_most, nonneg, option, positive, positive_speed
from ..errors import ParameterError
from ..grid import GridGeometry
from .consensus import exchange, random_matching
from .occupancy import OccupancyConfig, OccupancyMap, update
from .lidar import LidarConfig, scan


def _levy_alpha(v):
    return None if v > 1.0 else "an exponent alpha > 1"


@dataclass(frozen=True)
class ExplorationConfig:
    """``[exploration]``: the swarm and its walk (section 7.3; the thesis's speeds are at most 0.4 m/s)."""

    strategy: Literal["levy", "mi-levy", "frontier"] = option(
        "levy", doc="how robots choose headings: uniform Lévy walks (eq. 7.2) | Lévy steps in the direction of "
        "the most information (eqs. 7.5-7.9) | to the nearest frontier of the robot's map (Yamauchi's baseline)")
    robots: int = option(5, check=positive, doc="number of robots")
    duration_s: float = option(120.0, check=positive, doc="exploration time, s")
    dt_s: float = option(0.2, check=positive, doc="time step, s")
    speed_mps: float = option(0.4, check=positive_speed, doc="speed, m/s (the thesis's maximum 0.4)")
    levy_alpha: float = option(1.5, check=_levy_alpha, doc="Lévy exponent alpha of eq. 7.2 (thesis 1.5)")
    levy_min_m: float = option(0.2, check=positive, doc="least step length l_min, m")
    levy_max_m: float = option(10.0, check=positive, doc="step lengths are capped here, m")
    record_every_s: float = option(1.0, check=positive, doc="interval between recorded metrics, s")
    mi_headings: int = option(16, check=at_most(10_000), doc="mi-levy: candidate headings per step (evenly, random offset)")
    mi_beams: int = option(12, check=at_most(10_000), doc="mi-levy: beams per pose in eq. 7.9 (evenly over the lidar's span)")
    mi_poses: int = option(3, check=at_most(10_000), doc="mi-levy: poses along the segment in eq. 7.9")
    mi_spacing_m: float = option(0.5, check=positive, doc="mi-levy: distance between those poses, m")
    mi_min_bits: float = option(0.05, check=nonneg, doc="mi-levy: beams with less information are left out of 7.9")

    def consistency(self):
        """A step shorter than the cap; a run and a record interval of at least one time step."""
        if not self.levy_min_m < self.levy_max_m:
            return "levy_min_m", self.levy_min_m, f"a least step below levy_max_m = {self.levy_max_m}"
        for key in ("duration_s", "record_every_s"):
            if getattr(self, key) < self.dt_s:
                return key, getattr(self, key), f"at least one step (dt_s = {self.dt_s})"
        return None


@dataclass(frozen=True)
class CommunicationConfig:
    """``[communication]``: map sharing between robots in range (section 7.4.2)."""

    broadcast_range_m: float = option(2.0, check=nonneg, doc="robots closer than b_r exchange maps, m")
    exchange_every_s: float = option(1.0, check=positive, doc="interval between exchanges, s")


def levy_steps(n: int, *, alpha: float, l_min: float, l_max: float, rng: np.random.Generator) -> np.ndarray:
    """``n`` Lévy step lengths (eq. 7.2): l = l_min u^(-1/(alpha - 1)), u uniform in (0, 1], capped at
    ``l_max`` (m). Below the cap they follow the Pareto law P(L > l) = (l_min / l)^(alpha - 1)."""
    u = 1.0 - rng.random(n)  # in (0, 1]
    return np.minimum(l_min * u ** (-1.0 / (alpha - 1.0)), l_max)


@dataclass(frozen=True, eq=False)
class Exploration:
    """Result of :func:`explore`: every robot's final map, the recorded times (s), per-robot coverage,
    entropy (bits) and misclassified fraction of the observed cells at ``threshold`` (times, robots),
    the swarm's union coverage (times,), the final positions and headings (robots, 3), the exchanges
    made, and with ``frames`` the animation's frames: (t s, positions (robots, 2), robot 0's map as
    uint8 (ny, nx), 254 (1 - P) where observed, 255 where not)."""

    maps: tuple[OccupancyMap, ...]
    times_s: np.ndarray
    coverage: np.ndarray
    coverage_union: np.ndarray
    entropy_bits: np.ndarray
    misclassified: np.ndarray
    threshold: float
    poses: np.ndarray
    exchanges: int
    frames: tuple = ()

    def consensus_spread(self) -> np.ndarray:
        """Fig. 7.11a: each robot's 2-norm of its P map over the largest such norm (robots,)."""
        norms = np.array([np.linalg.norm(m.occupancy()[0]) for m in self.maps])
        return norms / norms.max()


def reachable(occupied: np.ndarray) -> np.ndarray:
    """The largest 4-connected free component of ``occupied`` (ny, nx): where a swarm can start and
    what it can cover (floor plans have closed rooms and free cells inside walls)."""
    from scipy import ndimage

    labels, n = ndimage.label(~occupied, structure=ndimage.generate_binary_structure(2, 1))
    if n == 0:
        return np.zeros(occupied.shape, bool)
    return labels == 1 + int(np.argmax(np.bincount(labels.ravel())[1:]))


@njit(cache=True)
def _free_paths(occ, gx0, gy0, dx, dy, xy, u, step, substeps, ok):
    """Clear ``ok[i]`` where robot i's move of ``step[i]`` m along ``u[i]`` from ``xy[i]``, checked at
    ``substeps`` evenly spaced points, enters an occupied cell of ``occ`` or leaves the grid (the
    grid's closed extent counts as inside, as :meth:`GridGeometry.to_index` has it)."""
    ny, nx = occ.shape
    for i in range(xy.shape[0]):
        for s in range(1, substeps + 1):
            f = s / substeps
            fx = (xy[i, 0] + f * step[i] * u[i, 0] - gx0) / dx
            fy = (xy[i, 1] + f * step[i] * u[i, 1] - gy0) / dy
            if not (0.0 <= fx <= nx and 0.0 <= fy <= ny):
                ok[i] = False
                break
            if occ[min(int(math.floor(fy)), ny - 1), min(int(math.floor(fx)), nx - 1)]:
                ok[i] = False
                break


def _frame(m: OccupancyMap) -> np.ndarray:
    p, obs = m.occupancy()
    return np.where(obs, np.round(254 * (1.0 - p)), 255).astype(np.uint8)


class _Frontiers:
    """The frontier baseline's state (:mod:`swarmmap.explore.frontier`): per robot the path to its goal (world
    waypoints), the goal cell, the cells it bumped into (a contact sensor: never planned through
    again), the goals it gave up (bumped into three times: blacklisted, 0.25 m round) and whether it
    has no frontier left (then it stands still; every second it looks again, as exchanges may bring
    new frontiers). A robot re-plans on arrival, when its goal is no longer a frontier of its map
    (checked every ``replan_every`` steps) and when it is blocked."""

    def __init__(self, n: int, grid: GridGeometry, *, free_below: float, replan_every: int):
        self.grid, self.free_below, self.every = grid, free_below, replan_every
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

    def _plan(self, i: int, m: OccupancyMap, xy) -> None:
        from .frontier import nearest_frontier

        p, obs = m.occupancy()
        iy, ix, _ = self.grid.to_index(np.asarray(xy).reshape(1, 2), outside="mask")
        start = (int(iy[0]), int(ix[0]))
        kw = dict(free_below=self.free_below, exclude=self.black[i], blocked=self.bumped[i])
        cells = nearest_frontier(p, obs, start, **kw)
        if not len(cells):  # hemmed in by the one-cell margin (the robot stands by a wall): without it
            cells = nearest_frontier(p, obs, start, inflate=0, **kw)
        if self.goals[i] is None or not len(cells) or tuple(cells[-1]) != self.goals[i]:
            self.bumps[i] = 0
        self.stuck[i] = len(cells) == 0
        self.goals[i] = tuple(cells[-1]) if len(cells) else None
        self.paths[i] = self.grid.to_world(cells[1:, 0], cells[1:, 1]).reshape(-1, 2) if len(cells) else np.zeros((0, 2))
        self.pending[i] = False

    def replan(self, k: int, maps, xy) -> None:
        for i, m in enumerate(maps):
            if k % self.every == 0 and not self.pending[i]:
                self.pending[i] = self.stuck[i] or (self.goals[i] is not None and not self._still_frontier(m, *self.goals[i]))
            if self.pending[i] or (len(self.paths[i]) == 0 and not self.stuck[i]):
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

    def steer(self, xy, heading, step):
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

    def moved(self, tried, ok) -> None:
        """After a step: robots not ``ok`` were blocked on the way to ``tried`` (n, 2) m."""
        r, disc = self.r, self.disc
        ny, nx = self.grid.shape
        for i in np.flatnonzero(~ok):
            iy, ix, _ = self.grid.to_index(tried[i].reshape(1, 2), outside="mask")
            self.bumped[i][iy[0], ix[0]] = True
            self.bumps[i] += 1
            if self.bumps[i] >= 3 and self.goals[i] is not None:  # give the goal up
                gy, gx = self.goals[i]
                y0, x0 = max(gy - r, 0), max(gx - r, 0)
                self.black[i][y0:gy + r + 1, x0:gx + r + 1] |= disc[y0 - gy + r:min(gy + r + 1, ny) - gy + r,
                                                                      x0 - gx + r:min(gx + r + 1, nx) - gx + r]
            self.pending[i] = True


def _mi_heading(m: OccupancyMap, xy, theta: float, length: float, ex: ExplorationConfig, lidar: LidarConfig,
                rng: np.random.Generator, *, blocked: bool, free_below: float) -> float:
    """The heading of a new Lévy step of ``length`` m by eq. 7.5 with 7.9 (:func:`swarmmap.explore.information.heading_scores`)
    on the robot's own map, among ``mi_headings`` evenly spaced candidates with a random offset; after
    a ``blocked`` step (the robot met an obstacle its map may not show yet) not within 45 degrees of
    ``theta``; a uniform heading where no candidate scores. The segment stops at the first cell not
    known free (P >= ``free_below``)."""
    from .information import heading_scores

    reach = min(length, ex.mi_poses * ex.mi_spacing_m) + lidar.range_max_m + 2 * max(m.grid.cell_m)
    dx, dy = m.grid.cell_m
    iy0 = int(np.floor((xy[1] - reach - m.grid.origin_m[1]) / dy))
    ix0 = int(np.floor((xy[0] - reach - m.grid.origin_m[0]) / dx))
    grid, p, _ = m.window(iy0, ix0, int(np.ceil(2 * reach / dy)) + 1, int(np.ceil(2 * reach / dx)) + 1)
    headings = rng.uniform(0, 2 * np.pi / ex.mi_headings) + np.linspace(-np.pi, np.pi, ex.mi_headings, endpoint=False)
    beams = (np.linspace(-np.pi, np.pi, ex.mi_beams, endpoint=False) if lidar.span_rad >= 2 * np.pi - 1e-9
             else np.linspace(-0.5 * lidar.span_rad, 0.5 * lidar.span_rad, ex.mi_beams))
    scores = heading_scores(p, grid, (xy[0], xy[1], theta), headings, length_m=length,
                            range_max=lidar.range_max_m, sigma=max(lidar.range_std_m, 1e-3), beam_angles=beams,
                            poses=ex.mi_poses, spacing_m=ex.mi_spacing_m, min_bits=ex.mi_min_bits,
                            speed_mps=ex.speed_mps, blocked_p=free_below)
    if blocked:
        scores[np.abs(np.angle(np.exp(1j * (headings - theta)))) < np.pi / 4] = -1.0
    if not np.any(scores > 0):
        return float(rng.uniform(-np.pi, np.pi))  # nothing to learn nearby: a plain Lévy heading
    return float(headings[int(np.argmax(scores))])


def explore(domain, *, exploration: ExplorationConfig = ExplorationConfig(), lidar: LidarConfig = LidarConfig(),
            occupancy: OccupancyConfig = OccupancyConfig(), communication: CommunicationConfig = CommunicationConfig(),
            rng: np.random.Generator | int | None = None, frames: int = 0, progress=None) -> Exploration:
    """Explore ``domain`` (see the module docstring); ``rng`` drives the start, the walks, the noise
    and the pairings. The robots start at random cells of the largest free component, and coverage
    counts that component's cells. ``frames`` > 0 keeps that many evenly spaced snapshots of the
    robots and robot 0's map for an animation.

    Examples
    --------
    Three robots on Lévy walks in the 16 m cave for 60 s, sharing maps by consensus:

    >>> from swarmmap.domains import builtin
    >>> from swarmmap.explore.run import ExplorationConfig, explore
    >>> r = explore(builtin("cave-16m"), exploration=ExplorationConfig(robots=3, duration_s=60.0), rng=1)
    >>> r.coverage.shape, 0.0 < float(r.coverage_union[-1]) < 1.0, r.exchanges > 0
    ((61, 3), True, True)
    """
    rng = np.random.default_rng(rng)
    ex = exploration
    sense = GridGeometry.covering(domain.origin_m, domain.size_m, min(0.02, occupancy.resolution_m / 2))
    occ = domain.rasterize(sense)
    occ_u8 = np.ascontiguousarray(occ, dtype=np.uint8)
    room = reachable(occ)
    maps_grid = GridGeometry.covering(domain.origin_m, domain.size_m, occupancy.resolution_m)
    iy, ix, _ = sense.to_index(maps_grid.centres().reshape(-1, 2), outside="mask")
    true_free = room[iy, ix].reshape(maps_grid.shape)
    n = ex.robots
    free_cells = np.argwhere(room)
    if len(free_cells) < n:
        raise ParameterError("robots", n, f"at most the {len(free_cells)} free cells of the domain's free space")
    start = free_cells[rng.choice(len(free_cells), n, replace=False)]
    xy = sense.to_world(start[:, 0], start[:, 1]).reshape(-1, 2)
    heading = rng.uniform(-np.pi, np.pi, n)
    step_start, stalls = xy.copy(), np.zeros(n, int)  # mi-levy: where each step began, blocked short steps
    left = levy_steps(n, alpha=ex.levy_alpha, l_min=ex.levy_min_m, l_max=ex.levy_max_m, rng=rng)
    maps = tuple(OccupancyMap(maps_grid, occupancy) for _ in range(n))
    angles = lidar.angles()
    threshold = occupancy.fixed_threshold
    steps = max(1, int(round(ex.duration_s / ex.dt_s)))
    scan_every = max(1, int(round(1.0 / (lidar.rate_hz * ex.dt_s))))
    share_every = max(1, int(round(communication.exchange_every_s / ex.dt_s)))
    record_every = max(1, int(round(ex.record_every_s / ex.dt_s)))
    records = np.unique(np.append(np.arange(0, steps + 1, record_every), steps))
    shots = set(records[np.linspace(0, len(records) - 1, min(frames, len(records))).round().astype(int)].tolist()) \
        if frames > 0 else set()
    times, cov, cov_union, ent, wrong, snaps = [], [], [], [], [], []
    n_free = true_free.sum()
    frontiers = _Frontiers(n, maps_grid, free_below=occupancy.free_below, replan_every=max(1, int(round(1.0 / ex.dt_s)))) \
        if ex.strategy == "frontier" else None
    union, union_seen = np.zeros(true_free.shape, bool), [{} for _ in maps]
    exchanges = 0
    for k in range(steps + 1):
        if k % share_every == 0 and communication.broadcast_range_m > 0:
            for i, j in random_matching(xy, communication.broadcast_range_m, rng=rng):
                exchange(maps[i], maps[j])
                exchanges += 1
        if k % scan_every == 0:
            poses = np.column_stack([xy, heading])
            ranges = scan(occ_u8, sense, poses, lidar, others=xy, rng=rng)
            for m, pose, z in zip(maps, poses, ranges):
                update(m, pose, angles, z, range_max=lidar.range_max_m, sigma=lidar.range_std_m)
        if k % record_every == 0 or k == steps:
            covered, bits, seen, bad = np.array([m.metrics(true_free, threshold=threshold, cache="explore")
                                                 for m in maps]).T
            tc = occupancy.tile_cells
            for m, seen_versions in zip(maps, union_seen):  # the swarm's observed cells (they only grow)
                for key, t in m.tiles.items():
                    if seen_versions.get(key) != t.version:
                        seen_versions[key] = t.version
                        part = union[key[0] * tc:(key[0] + 1) * tc, key[1] * tc:(key[1] + 1) * tc]
                        part |= t.observed[: part.shape[0], : part.shape[1]]
            times.append(k * ex.dt_s)
            cov.append(covered / n_free)
            cov_union.append((union & true_free).sum() / n_free)
            ent.append(bits)
            wrong.append(np.divide(bad, seen, out=np.full(n, np.nan), where=seen > 0))
            if k in shots:
                snaps.append((k * ex.dt_s, xy.copy(), _frame(maps[0])))
            if progress is not None:
                progress("explore", k / steps)
        if k == steps:
            break
        # the walk: move, or end the step where the move is blocked, then draw new steps (or steer along
        # the frontier path)
        step = np.full(n, ex.speed_mps * ex.dt_s)
        if frontiers is not None:
            frontiers.replan(k, maps, xy)
            heading, step = frontiers.steer(xy, heading, step)
        u = np.column_stack([np.cos(heading), np.sin(heading)])
        new = xy + step[:, None] * u
        ok = (left > 0) | (frontiers is not None)
        _free_paths(occ_u8, sense.origin_m[0], sense.origin_m[1], sense.cell_m[0], sense.cell_m[1], xy, u, step,
                    int(np.ceil(step.max() / (0.5 * min(sense.cell_m)))), ok)
        xy = np.where(ok[:, None], new, xy)
        if frontiers is not None:
            frontiers.moved(new, ok | (step == 0))
            continue
        left = np.where(ok, left - step, 0.0)
        ended = left <= 0
        if ended.any():
            idx = np.flatnonzero(ended)
            if ex.strategy == "mi-levy":  # the step's length first: the segment of eq. 7.9 needs it
                left[idx] = levy_steps(len(idx), alpha=ex.levy_alpha, l_min=ex.levy_min_m, l_max=ex.levy_max_m, rng=rng)
                # a robot whose last steps each ended blocked near where they began is held by information
                # it cannot reach (a pocket seen through a crack): its next heading is a plain Lévy one
                short = np.hypot(*(xy[idx] - step_start[idx]).T) < ex.levy_min_m
                stalls[idx] = np.where(short & ~ok[idx], stalls[idx] + 1, 0)
                for i in idx:
                    if stalls[i] >= 3:
                        heading[i], stalls[i] = rng.uniform(-np.pi, np.pi), 0
                    else:
                        heading[i] = _mi_heading(maps[i], xy[i], heading[i], left[i], ex, lidar, rng,
                                                 blocked=not ok[i], free_below=occupancy.free_below)
                step_start[idx] = xy[idx]
            else:
                heading[idx] = rng.uniform(-np.pi, np.pi, len(idx))
                left[idx] = levy_steps(len(idx), alpha=ex.levy_alpha, l_min=ex.levy_min_m, l_max=ex.levy_max_m, rng=rng)
    return Exploration(maps=maps, times_s=np.array(times), coverage=np.array(cov), coverage_union=np.array(cov_union),
                       entropy_bits=np.array(ent), misclassified=np.array(wrong), threshold=threshold,
                       poses=np.column_stack([xy, heading]), exchanges=exchanges, frames=tuple(snaps))


