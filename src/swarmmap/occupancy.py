"""Occupancy maps from laser scans, and consensus map sharing (thesis chapter 7, sections 7.4-7.4.4).

One :class:`OccupancyMap` per robot (or per log): a grid over the domain stored in square tiles
allocated on first touch, so memory grows with the explored area, not with the domain. Each tile
holds the stored quantity and an observed mask. Two inverse sensor models (``[occupancy] model``):

* ``"thesis"``: the update rule u of Algorithm 4 with l_r and l_u of eqs. 7.10-7.12. P starts at 1
  ("unexplored") and is multiplied by u; it is stored as L = -ln P, so products are sums. A cell
  several beams of one scan touch takes the largest l over them (Algorithm 4's max).
* ``"log-odds"``: the Bayesian log-odds update with clamping (the OctoMap convention): a cell holding
  a beam's end gains ``l_occ``, one a beam passes through ``l_free``; in one scan a cell is updated
  once, occupied winning over free.

:func:`update` applies one scan, from the simulator's lidar or from a log, the same way.
:func:`exchange` is one step of the consensus protocol (eq. 7.13 with weights 1/2): two robots
average their maps, L <- (L_a + L_b) / 2, tile by tile, touching only the tiles whose contents differ
(a digest per tile, recomputed when the tile changes), which gives the same maps as averaging the
whole grids. :func:`random_matching` pairs robots within broadcast range, each with at most one
partner (a random maximal matching, so the averaging stays doubly stochastic), without using
identities.
"""
from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numba import njit

from .config import option, positive, probability
from .grid import GridGeometry
from .sim.lidar import traversal_start, traversal_step


@dataclass(frozen=True)
class OccupancyConfig:
    """``[occupancy]``: the robots' maps and their inverse sensor model (section 7.4.1)."""

    model: Literal["thesis", "log-odds"] = option("thesis", doc="Algorithm 4 in -ln P | log-odds with clamping")
    resolution_m: float = option(0.05, check=positive, doc="map cell size, m")
    tile_cells: int = option(64, check=positive, doc="cells per side of a tile (allocated on first touch)")
    p_free: float = option(0.4, check=probability, doc="thesis: l at the sensor (s = 0), p_f of eqs. 7.11-7.12")
    p_far: float = option(0.95, check=probability, doc="thesis: l at s_max, p_a of eqs. 7.11-7.12")
    p_hit: float = option(1.0, check=probability, doc="thesis: l at a beam's end, p_hit of eq. 7.11")
    l_occ: float = option(0.85, doc="log-odds: added where a beam ends, logit(0.7)")
    l_free: float = option(-0.4, doc="log-odds: added where a beam passes, logit(0.4)")
    l_min: float = option(-2.0, doc="log-odds: clamp below, logit(0.12)")
    l_max: float = option(3.5, doc="log-odds: clamp above, logit(0.97)")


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


def thesis_l(s: np.ndarray, z: float, *, range_max: float, sigma: float, p_free: float, p_far: float,
             p_hit: float) -> np.ndarray:
    """l of eqs. 7.10-7.12 for cells at distances ``s`` (m) from the sensor on a beam that measured ``z``:
    l_r (reflected) for z <= s_max - sigma, else l_u."""
    s = np.asarray(s, float)
    ramp = (p_far - p_free) / range_max * s + p_free
    if z <= range_max - sigma:
        return np.where(s < z - sigma, ramp, p_hit)
    return np.where(s < range_max - sigma, ramp, p_far)


@dataclass(eq=False)
class Tile:
    """One tile: the stored quantity (T, T) and the observed mask; ``digest`` caches a hash of both."""

    values: np.ndarray
    observed: np.ndarray
    digest: bytes | None = None

    def stamp(self) -> bytes:
        if self.digest is None:
            self.digest = hashlib.blake2b(self.values.tobytes() + self.observed.tobytes(), digest_size=16).digest()
        return self.digest


@dataclass(eq=False)
class OccupancyMap:
    """A robot's map over ``grid`` (the domain's cells at ``config.resolution_m``) in tiles."""

    grid: GridGeometry
    config: OccupancyConfig
    tiles: dict = field(default_factory=dict)

    @classmethod
    def over(cls, domain, config: OccupancyConfig) -> "OccupancyMap":
        return cls(GridGeometry.covering(domain.origin_m, domain.size_m, config.resolution_m), config)

    def tile(self, ty: int, tx: int) -> Tile:
        t = self.tiles.get((ty, tx))
        if t is None:
            n = self.config.tile_cells
            t = Tile(np.zeros((n, n)), np.zeros((n, n), bool))
            self.tiles[(ty, tx)] = t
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

    def occupancy(self) -> tuple[np.ndarray, np.ndarray]:
        """(P of occupancy (ny, nx), observed): exp(-L) for the thesis model (1 where unexplored),
        the logistic of the log-odds otherwise (0.5 where unobserved)."""
        vals, obs = self.dense()
        p = np.exp(-vals) if self.config.model == "thesis" else 1.0 / (1.0 + np.exp(-vals))
        return p, obs

    def observed_entropy(self, free: np.ndarray) -> tuple[int, float]:
        """(the observed cells that are True in ``free`` (ny, nx), the map's entropy in bits: eq. 7.1
        with its minus sign, unobserved cells at p = 0.5, 1 bit each), from the tiles alone."""
        n = self.config.tile_cells
        ny, nx = self.grid.shape
        covered, bits, observed = 0, 0.0, 0
        for (ty, tx), t in self.tiles.items():
            obs = t.observed[: ny - ty * n, : nx - tx * n]
            covered += int(np.count_nonzero(obs & free[ty * n:(ty + 1) * n, tx * n:(tx + 1) * n]))
            vals = t.values[: obs.shape[0], : obs.shape[1]][obs]
            p = np.exp(-vals) if self.config.model == "thesis" else 1.0 / (1.0 + np.exp(-vals))
            p = np.clip(p, 1e-12, 1 - 1e-12)
            bits += float(-np.sum(p * np.log2(p) + (1 - p) * np.log2(1 - p)))
            observed += obs.sum()
        return covered, bits + float(ny * nx - observed)

    def memory_bytes(self) -> int:
        return sum(t.values.nbytes + t.observed.nbytes for t in self.tiles.values())


def update(m: OccupancyMap, pose, angles: np.ndarray, ranges: np.ndarray, *, range_max: float,
           sigma: float = 0.0) -> None:
    """Apply one scan: ``pose`` (x, y, theta) of the sensor, beam ``angles`` relative to theta (rad),
    measured ``ranges`` (m); a range at or above ``range_max - sigma`` is a no-return (l_u)."""
    cfg, g = m.config, m.grid
    x, y, th = (float(v) for v in pose)
    ny, nx = g.shape
    cap = int(2 * (range_max / min(g.cell_m) + 2)) + 4
    iy_b, ix_b, s_b = np.empty(cap, np.int64), np.empty(cap, np.int64), np.empty(cap)
    cells: dict[tuple[int, int], float] = {}  # cell -> its update this scan (combined over beams)
    for a, z in zip(angles, ranges):
        ux, uy = math.cos(th + a), math.sin(th + a)
        hit = z <= range_max - sigma
        length = min(z, range_max)
        k = beam_cells(g.origin_m[0], g.origin_m[1], g.cell_m[0], g.cell_m[1], x, y, ux, uy, length, iy_b, ix_b, s_b)
        iy, ix, s = iy_b[:k], ix_b[:k], s_b[:k]
        ok = (iy >= 0) & (iy < ny) & (ix >= 0) & (ix < nx)
        if cfg.model == "thesis":
            vals = thesis_l(s, z, range_max=range_max, sigma=sigma, p_free=cfg.p_free, p_far=cfg.p_far,
                            p_hit=cfg.p_hit)
            for c in zip(iy[ok].tolist(), ix[ok].tolist(), vals[ok].tolist()):
                key = (c[0], c[1])
                cells[key] = max(cells.get(key, 0.0), c[2])  # Algorithm 4: the largest l over the beams
        else:
            end = np.zeros(k, bool)
            if hit and k:
                end[-1] = True
            for cy, cx, e in zip(iy[ok].tolist(), ix[ok].tolist(), end[ok].tolist()):
                key = (cy, cx)
                cells[key] = max(cells.get(key, 0.0), 1.0 if e else 0.5)  # occupied wins over free
    n = cfg.tile_cells
    touched: dict[tuple[int, int], Tile] = {}
    for (cy, cx), v in cells.items():
        t = touched.get((cy // n, cx // n))
        if t is None:
            t = touched[(cy // n, cx // n)] = m.tile(cy // n, cx // n)
        ly, lx = cy % n, cx % n
        if cfg.model == "thesis":
            t.values[ly, lx] += -math.log(v) if v > 0 else 50.0
        else:
            t.values[ly, lx] = min(cfg.l_max, max(cfg.l_min, t.values[ly, lx] + (cfg.l_occ if v == 1.0 else cfg.l_free)))
        t.observed[ly, lx] = True
    for t in touched.values():
        t.digest = None


def exchange(a: OccupancyMap, b: OccupancyMap) -> int:
    """One consensus exchange between two maps (eq. 7.13, weights 1/2): both become the average of
    the two, tile by tile (a tile one map lacks counts as untouched: L = 0, unobserved). Tiles whose
    contents already agree are skipped. Returns the number of tiles averaged."""
    done = 0
    for key in set(a.tiles) | set(b.tiles):
        ta, tb = a.tile(*key), b.tile(*key)
        if ta.stamp() == tb.stamp():
            continue
        avg = 0.5 * (ta.values + tb.values)
        obs = ta.observed | tb.observed
        ta.values, tb.values = avg, avg.copy()
        ta.observed, tb.observed = obs, obs.copy()
        ta.digest = tb.digest = None
        done += 1
    return done


def random_matching(positions: np.ndarray, broadcast_range_m: float, *,
                    rng: np.random.Generator | int | None = None) -> list[tuple[int, int]]:
    """A random maximal matching of the disc graph (robots within ``broadcast_range_m`` of each other):
    the edges in random order, each taken if neither end is taken yet."""
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(rng)
    pairs = np.array(sorted(cKDTree(np.asarray(positions, float)).query_pairs(broadcast_range_m)),
                     dtype=np.int64).reshape(-1, 2)
    taken = np.zeros(len(positions), bool)
    out = []
    for i, j in pairs[rng.permutation(len(pairs))]:
        if not taken[i] and not taken[j]:
            taken[i] = taken[j] = True
            out.append((int(i), int(j)))
    return out
