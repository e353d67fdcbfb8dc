"""Exploration by Lévy walks with lidar scans and consensus map sharing (thesis chapter 7, part 1).

:func:`explore` advances a swarm of point robots with exact localization (the chapter-7
assumption) on Lévy walks (eq. 7.2): each step a uniform heading and a length l = l_min u^(-1/(alpha-1)),
capped at ``levy_max_m`` (with alpha = 1.5 the lengths have an infinite mean), walked at constant
speed and ended early where the next move would enter an obstacle or leave the domain. Every scan
period each robot scans (:mod:`swarmmap.sim.lidar`) and, every exchange period, robots within
broadcast range are paired (:func:`swarmmap.occupancy.random_matching`) and average their maps
before they add their own scans (eq. 7.13: averaging first, then the robot's own scan). It records,
every ``record_every_s``, each robot's coverage (observed true-free cells over all true-free cells), the
swarm's union coverage, each robot's map entropy (eq. 7.1 with its minus sign, in bits, unobserved
cells at p = 0.5) and returns a frozen :class:`Exploration`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from .config import nonneg, option, positive
from .errors import ParameterError
from .grid import GridGeometry
from .occupancy import OccupancyConfig, OccupancyMap, exchange, random_matching, update
from .sim.lidar import LidarConfig, scan


def _levy_alpha(v):
    return None if v > 1.0 else "an exponent alpha > 1"


@dataclass(frozen=True)
class ExplorationConfig:
    """``[exploration]``: the swarm and its walk (section 7.3; the thesis's speeds are at most 0.4 m/s)."""

    strategy: Literal["levy"] = option("levy", doc="how robots choose headings: Lévy walks (eq. 7.2)")
    robots: int = option(5, check=positive, doc="number of robots")
    duration_s: float = option(120.0, check=positive, doc="exploration time, s")
    dt_s: float = option(0.2, check=positive, doc="time step, s")
    speed_mps: float = option(0.4, check=positive, doc="speed, m/s (the thesis's maximum 0.4)")
    levy_alpha: float = option(1.5, check=_levy_alpha, doc="Lévy exponent alpha of eq. 7.2 (thesis 1.5)")
    levy_min_m: float = option(0.2, check=positive, doc="least step length l_min, m")
    levy_max_m: float = option(10.0, check=positive, doc="step lengths are capped here, m")
    record_every_s: float = option(1.0, check=positive, doc="interval between recorded metrics, s")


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


def _frame(m: OccupancyMap) -> np.ndarray:
    p, obs = m.occupancy()
    return np.where(obs, np.round(254 * (1.0 - p)), 255).astype(np.uint8)


def explore(domain, *, exploration: ExplorationConfig = ExplorationConfig(), lidar: LidarConfig = LidarConfig(),
            occupancy: OccupancyConfig = OccupancyConfig(), communication: CommunicationConfig = CommunicationConfig(),
            rng: np.random.Generator | int | None = None, frames: int = 0, progress=None) -> Exploration:
    """Explore ``domain`` (see the module docstring); ``rng`` drives the start, the walks, the noise
    and the pairings. The robots start at random cells of the largest free component, and coverage
    counts that component's cells. ``frames`` > 0 keeps that many evenly spaced snapshots of the
    robots and robot 0's map for an animation."""
    rng = np.random.default_rng(rng)
    ex = exploration
    sense = GridGeometry.covering(domain.origin_m, domain.size_m, min(0.02, occupancy.resolution_m / 2))
    occ = domain.rasterize(sense)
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
    caches = [{} for _ in maps]
    union, union_seen = np.zeros(true_free.shape, bool), [{} for _ in maps]
    exchanges = 0
    for k in range(steps + 1):
        if k % share_every == 0 and communication.broadcast_range_m > 0:
            for i, j in random_matching(xy, communication.broadcast_range_m, rng=rng):
                exchange(maps[i], maps[j])
                exchanges += 1
        if k % scan_every == 0:
            poses = np.column_stack([xy, heading])
            ranges = scan(occ, sense, poses, lidar, others=xy, rng=rng)
            for m, pose, z in zip(maps, poses, ranges):
                update(m, pose, angles, z, range_max=lidar.range_max_m, sigma=lidar.range_std_m)
        if k % record_every == 0 or k == steps:
            covered, bits, seen, bad = np.array([m.metrics(true_free, threshold=threshold, cache=c)
                                                 for m, c in zip(maps, caches)]).T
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
        # the walk: move, or end the step where the move is blocked, then draw new steps
        d = ex.speed_mps * ex.dt_s
        u = np.column_stack([np.cos(heading), np.sin(heading)])
        new = xy + d * u
        ok = left > 0
        for f in np.linspace(0.0, 1.0, int(np.ceil(d / (0.5 * min(sense.cell_m)))) + 1)[1:]:  # the whole path
            iy, ix, inside = sense.to_index(xy + f * d * u, outside="mask")
            ok &= inside & ~occ[iy, ix]
        xy = np.where(ok[:, None], new, xy)
        left = np.where(ok, left - d, 0.0)
        ended = left <= 0
        if ended.any():
            heading[ended] = rng.uniform(-np.pi, np.pi, int(ended.sum()))
            left[ended] = levy_steps(int(ended.sum()), alpha=ex.levy_alpha, l_min=ex.levy_min_m,
                                     l_max=ex.levy_max_m, rng=rng)
    return Exploration(maps=maps, times_s=np.array(times), coverage=np.array(cov), coverage_union=np.array(cov_union),
                       entropy_bits=np.array(ent), misclassified=np.array(wrong), threshold=threshold,
                       poses=np.column_stack([xy, heading]), exchanges=exchanges, frames=tuple(snaps))


