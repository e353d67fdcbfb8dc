"""Exploration with lidar scans and consensus map sharing (thesis chapter 7).

:func:`explore` advances a swarm of point robots with exact localization (the chapter-7
assumption) under one of the strategies of :mod:`swarmmap.explore.strategy` (``[exploration]
strategy``): ``levy`` and ``mi-levy`` (:mod:`swarmmap.explore.levy`: Lévy walks, eq. 7.2, and
the same steps in the heading of the most information, eqs. 7.5-7.9), ``frontier-nearest``
(:mod:`swarmmap.explore.frontier`: to the nearest frontier of the robot's own map; ``frontier``)
and ``frontier-coordinated`` and ``frontier-cost`` (:mod:`swarmmap.explore.coordinated`: Burgard's
coordination, explore_lite's cost).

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

import numpy as np
from numba import njit

from ..errors import ParameterError
from ..grid import GridGeometry
from .config import CommunicationConfig, ExplorationConfig
from .consensus import exchange, random_matching
from .levy import levy_steps
from .lidar import LidarConfig, free_squares, scan
from .occupancy import OccupancyConfig, OccupancyMap, update_scans
from .overlap import Overlap
from .tilestats import SwarmStats
from .strategy import STRATEGIES


@dataclass(frozen=True, eq=False)
class Exploration:
    """Result of :func:`explore`: every robot's final map, the recorded times (s), per-robot coverage,
    entropy (bits) and misclassified fraction of the observed cells at ``threshold`` (times, robots),
    the swarm's union coverage (times,), the final positions and headings (robots, 3), the exchanges
    made, each robot's path length so far (times, robots) m, the bytes the swarm exchanged so far
    (times,; :func:`exchange_bytes`), the overlap of the robots' own observations so far (times,;
    :mod:`swarmmap.explore.overlap`), and with ``frames`` the animation's frames: (t s, positions
    (robots, 2), robot 0's map as uint8 (ny, nx), 254 (1 - P) where observed, 255 where not) and
    in ``frame_scans`` every robot's last scan at each frame: (t s of the scan, the poses it was
    taken from (robots, 3) m and rad, the ranges (robots, beams) m, float32)."""

    maps: tuple[OccupancyMap, ...]
    times_s: np.ndarray
    coverage: np.ndarray
    coverage_union: np.ndarray
    entropy_bits: np.ndarray
    misclassified: np.ndarray
    threshold: float
    poses: np.ndarray
    exchanges: int
    path_m: np.ndarray
    bytes_exchanged: np.ndarray
    overlap: np.ndarray
    frames: tuple = ()
    frame_scans: tuple = ()

    def consensus_spread(self) -> np.ndarray:
        """Fig. 7.11a: each robot's 2-norm of its P map over the largest such norm (robots,)."""
        norms = np.array([np.linalg.norm(m.occupancy()[0]) for m in self.maps])
        return norms / norms.max()


def exchange_bytes(listed: int, averaged: int, tile_cells: int) -> int:
    """The bytes of one exchange as it would be sent: each robot sends the list of its tiles (a key of
    two int16 and a content id of eight bytes, 12 bytes a tile; ``listed`` tiles of the two), then
    each sends every tile the two lists show to differ (``averaged``): its key (4 bytes), its log-odds
    as float32 (4 bytes a cell) and its observed mask packed one bit a cell."""
    cells = tile_cells * tile_cells
    return 12 * listed + 2 * averaged * (4 + 4 * cells + (cells + 7) // 8)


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
    >>> from swarmmap.explore import ExplorationConfig, explore
    >>> r = explore(builtin("cave-16m"), exploration=ExplorationConfig(robots=3, duration_s=60.0), rng=1)
    >>> r.coverage.shape, 0.0 < float(r.coverage_union[-1]) < 1.0, r.exchanges > 0
    ((61, 3), True, True)
    """
    rng = np.random.default_rng(rng)
    ex = exploration
    sense = GridGeometry.covering(domain.origin_m, domain.size_m, min(0.02, occupancy.resolution_m / 2))
    occ = domain.rasterize(sense)
    occ_u8 = np.ascontiguousarray(occ, dtype=np.uint8)
    free_sq = free_squares(occ_u8, cap=int(min(255, math.ceil(lidar.range_max_m / min(sense.cell_m)) + 2)))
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
    first = levy_steps(n, alpha=ex.levy_alpha, l_min=ex.levy_min_m, l_max=ex.levy_max_m, rng=rng)
    maps = OccupancyMap.swarm(maps_grid, occupancy, n)
    angles = lidar.angles()
    threshold = occupancy.fixed_threshold
    steps = max(1, int(round(ex.duration_s / ex.dt_s)))
    scan_every = max(1, int(round(1.0 / (lidar.rate_hz * ex.dt_s))))
    share_every = max(1, int(round(communication.exchange_every_s / ex.dt_s)))
    record_every = max(1, int(round(ex.record_every_s / ex.dt_s)))
    records = np.unique(np.append(np.arange(0, steps + 1, record_every), steps))
    shots = set(records[np.linspace(0, len(records) - 1, min(frames, len(records))).round().astype(int)].tolist()) \
        if frames > 0 else set()
    times, cov, cov_union, ent, wrong, snaps, paths, sent, shared = [], [], [], [], [], [], [], [], []
    kept_scans, last_scan = [], None
    travelled, sent_bytes, overlap = np.zeros(n), 0, Overlap(n, maps_grid.shape, free=true_free)
    n_free = true_free.sum()
    walker = STRATEGIES[ex.strategy](first, exploration=ex, lidar=lidar, occupancy=occupancy,
                                     communication=communication, grid=maps_grid, xy=xy)
    tiles = occupancy.tile_cells
    stats = SwarmStats(maps, true_free, threshold=threshold)
    exchanges = 0
    for k in range(steps + 1):
        if k % share_every == 0 and communication.broadcast_range_m > 0:
            for i, j in random_matching(xy, communication.broadcast_range_m, rng=rng):
                listed = len(maps[i].tiles) + len(maps[j].tiles)
                sent_bytes += exchange_bytes(listed, exchange(maps[i], maps[j]), tiles)
                exchanges += 1
        if k % scan_every == 0:
            poses = np.column_stack([xy, heading])
            ranges = scan(occ_u8, sense, poses, lidar, others=xy, rng=rng, free_sq=free_sq)
            last_scan = (k * ex.dt_s, poses, ranges)
            overlap.add(*update_scans(maps, poses, angles, ranges, range_max=lidar.range_max_m,
                                      sigma=lidar.range_std_m))
        if k % record_every == 0 or k == steps:
            covered, bits, seen, bad = stats().T
            times.append(k * ex.dt_s)
            cov.append(covered / n_free)
            cov_union.append(overlap.union_free / n_free)  # the union of the maps' observed cells
            ent.append(bits)
            wrong.append(np.divide(bad, seen, out=np.full(n, np.nan), where=seen > 0))
            paths.append(travelled.copy())
            sent.append(sent_bytes)
            shared.append(overlap.share())
            if k in shots:
                snaps.append((k * ex.dt_s, xy.copy(), _frame(maps[0])))
                kept_scans.append((last_scan[0], last_scan[1], np.array(last_scan[2], np.float32)))  # poses: new each scan
            if progress is not None:
                progress("explore", k / steps)
        if k == steps:
            break
        # the walk: the strategy steers, the robots move where the path is free, the strategy learns
        # which were blocked and draws new steps
        step = np.full(n, ex.speed_mps * ex.dt_s)
        heading, step = walker.steer(k, maps, xy, heading, step)
        u = np.column_stack([np.cos(heading), np.sin(heading)])
        new = xy + step[:, None] * u
        ok = walker.movable()
        _free_paths(occ_u8, sense.origin_m[0], sense.origin_m[1], sense.cell_m[0], sense.cell_m[1], xy, u, step,
                    int(np.ceil(step.max() / (0.5 * min(sense.cell_m)))), ok)
        travelled += np.where(ok, step, 0.0)
        xy = np.where(ok[:, None], new, xy)
        walker.moved(maps, xy, new, ok, step, heading, rng)
    return Exploration(maps=maps, times_s=np.array(times), coverage=np.array(cov), coverage_union=np.array(cov_union),
                       entropy_bits=np.array(ent), misclassified=np.array(wrong), threshold=threshold,
                       poses=np.column_stack([xy, heading]), exchanges=exchanges, path_m=np.array(paths),
                       bytes_exchanged=np.array(sent, np.int64), overlap=np.array(shared), frames=tuple(snaps),
                       frame_scans=tuple(kept_scans))


