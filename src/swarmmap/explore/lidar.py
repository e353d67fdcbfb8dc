"""A 2-D lidar (thesis section 7.2.1, forward model 7.3): exact ray casting on a domain's raster.

Each beam is traversed cell by cell (Amanatides and Woo's grid traversal, a numba kernel) until it
enters an occupied cell or reaches the maximum range; other robots, when ``see_robots``, occlude as
discs (the robots cannot tell a robot from a wall). The range is the distance to the entry point of
the first occupied cell (or disc), plus Gaussian noise, clipped to [0, s_max]; a beam that meets
nothing returns s_max (a no-return). The thesis gives only s_max = 2 m; the beam count, span, noise
and rate are parameters with the defaults below.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from ..config import at_most, nonneg, option, positive, sensor_range


def _span(v):
    return None if 0 < v <= 2 * math.pi + 1e-12 else "a span in (0, 2 pi] radians"


@dataclass(frozen=True)
class LidarConfig:
    """``[lidar]``: the robots' laser range sensor (section 7.2.1)."""

    beams: int = option(72, check=at_most(100_000), doc="beams per scan N_l")
    span_rad: float = option(2 * math.pi, check=_span, doc="angular span of a scan, rad (2 pi: all round)")
    range_max_m: float = option(2.0, check=sensor_range, doc="maximum range s_max, m (thesis: 2 m)")
    range_std_m: float = option(0.01, check=nonneg, doc="Gaussian range noise sigma, m")
    rate_hz: float = option(5.0, check=positive, doc="scans per second")
    see_robots: bool = option(True, doc="other robots occlude beams as discs")
    robot_radius_m: float = option(0.05, check=nonneg, doc="radius of a robot as an occluder, m")

    @property
    def angle_min(self) -> float:
        """The first beam's angle relative to the heading, rad (the Scans table's ``angle_min``)."""
        full = self.span_rad >= 2 * math.pi - 1e-12
        return -math.pi if full else (0.0 if self.beams == 1 else -0.5 * self.span_rad)

    @property
    def angle_increment(self) -> float:
        """The angle between beams, rad (the Scans table's ``angle_increment``)."""
        full = self.span_rad >= 2 * math.pi - 1e-12
        if self.beams == 1:
            return 0.0
        return self.span_rad / (self.beams if full else self.beams - 1)

    def angles(self) -> np.ndarray:
        """Beam angles relative to the heading, rad: ``angle_min + angle_increment * k``, evenly over
        the span and centred on 0 (an all-round span does not repeat its first beam), computed as a
        scan from a log computes them."""
        return self.angle_min + self.angle_increment * np.arange(self.beams)


@njit(cache=True, inline="always")
def traversal_start(gx0, gy0, dx, dy, x, y, ux, uy):
    """Amanatides and Woo's set-up for a ray from (x, y) along the unit (ux, uy) on the grid of origin
    (gx0, gy0) and cells (dx, dy): the start cell (ix, iy), the steps (+-1), the distances along the
    ray to the next vertical and horizontal cell boundaries, and between boundaries."""
    ix = int(math.floor((x - gx0) / dx))
    iy = int(math.floor((y - gy0) / dy))
    step_x = 1 if ux > 0 else -1
    step_y = 1 if uy > 0 else -1
    t_x = ((gx0 + (ix + (1 if ux > 0 else 0)) * dx) - x) / ux if ux != 0.0 else math.inf
    t_y = ((gy0 + (iy + (1 if uy > 0 else 0)) * dy) - y) / uy if uy != 0.0 else math.inf
    dt_x = dx / abs(ux) if ux != 0.0 else math.inf
    dt_y = dy / abs(uy) if uy != 0.0 else math.inf
    return ix, iy, step_x, step_y, t_x, t_y, dt_x, dt_y


@njit(cache=True, inline="always")
def traversal_step(ix, iy, step_x, step_y, t_x, t_y, dt_x, dt_y):
    """Cross into the next cell: (distance along the ray to its boundary, ix, iy, t_x, t_y)."""
    if t_x < t_y:
        return t_x, ix + step_x, iy, t_x + dt_x, t_y
    return t_y, ix, iy + step_y, t_x, t_y + dt_y


@njit(cache=True)
def _cast(occ, free_sq, gx0, gy0, dx, dy, x, y, ux, uy, s_max):
    """Distance along the unit direction (ux, uy) from (x, y) to the first occupied cell of ``occ``
    (uint8 (ny, nx)), or s_max. Leaving the grid counts as meeting a wall.

    ``free_sq`` (uint8 (ny, nx), or empty: cell by cell throughout) is :func:`free_squares`: where
    it is h >= 2, every cell within h - 1 cells (Chebyshev) of this one is free and on the grid, so
    the ray jumps to where it leaves that square and the traversal starts again just before it.
    The jump skips only free cells, so the first occupied cell is the same; its entry distance is
    computed from the restart point, equal to the cell-by-cell one to rounding."""
    ny, nx = occ.shape
    skip = free_sq.shape[0] == ny
    t0 = 0.0  # the distance travelled to the point the traversal (re)started from
    px, py = x, y
    jump = 2.0 * (dx + dy)  # a restart costs about as much as crossing a few cells
    while True:
        ix, iy, step_x, step_y, t_x, t_y, dt_x, dt_y = traversal_start(gx0, gy0, dx, dy, px, py, ux, uy)
        if ix < 0 or iy < 0 or ix >= nx or iy >= ny:
            return t0
        if occ[iy, ix]:
            return t0
        t = t0  # the distance to the current cell's entry
        jumped = False
        while not jumped:
            if skip and free_sq[iy, ix] >= 2:
                h = free_sq[iy, ix]
                # where the ray leaves the free square of half-width h - 1 cells around (ix, iy)
                bx = gx0 + (ix + h if ux > 0 else ix - h + 1) * dx
                by = gy0 + (iy + h if uy > 0 else iy - h + 1) * dy
                te = min((bx - x) / ux if ux != 0.0 else math.inf, (by - y) / uy if uy != 0.0 else math.inf)
                te -= 1e-9 * min(dx, dy)  # just inside the square: a free cell
                if te >= s_max:
                    return s_max
                if te > t + jump:
                    t0 = te
                    px, py = x + te * ux, y + te * uy
                    jumped = True
                    continue
            t, ix, iy, t_x, t_y = traversal_step(ix, iy, step_x, step_y, t_x, t_y, dt_x, dt_y)
            t += t0
            if t >= s_max:
                return s_max
            if ix < 0 or iy < 0 or ix >= nx or iy >= ny:
                return t
            if occ[iy, ix]:
                return t


def free_squares(occupied: np.ndarray, *, cap: int = 255) -> np.ndarray:
    """For each cell of a raster (True or nonzero = occupied), the Chebyshev distance in cells to
    the nearest occupied cell or to the outside of the raster (uint8, saturating at ``cap``): the
    half-width plus one of the free square around the cell, which :func:`cast_rays` jumps across.
    scipy's chessboard distance transform on the raster framed by occupied cells."""
    from scipy import ndimage

    framed = np.pad(np.asarray(occupied) == 0, 1, constant_values=False)
    d = ndimage.distance_transform_cdt(framed, metric="chessboard")[1:-1, 1:-1]
    return np.minimum(d, cap).astype(np.uint8)


@njit(cache=True, parallel=True)
def cast_rays(occ, free_sq, gx0, gy0, dx, dy, poses, angles, s_max, others, radius, out):
    """Ranges (n, m) of m beams from each of n poses (x, y, theta), written to ``out``, the poses in
    parallel; ``free_sq``: :func:`free_squares` of ``occ``, or empty (see :func:`_cast`).

    ``others`` (k, 2): robot positions that occlude as discs of ``radius`` (a robot's own disc, at
    distance 0 from its pose, is skipped). Returns the number of rays cast.
    """
    n = poses.shape[0]
    m = angles.shape[0]
    r2 = radius * radius
    reach2 = (s_max + radius) ** 2
    for i in prange(n):
        near = np.empty(others.shape[0], np.int64)
        x, y, th = poses[i, 0], poses[i, 1], poses[i, 2]
        k = 0
        for j in range(others.shape[0]):  # only robots within s_max can occlude
            if (others[j, 0] - x) ** 2 + (others[j, 1] - y) ** 2 <= reach2:
                near[k] = j
                k += 1
        for a in range(m):
            ux = math.cos(th + angles[a])
            uy = math.sin(th + angles[a])
            d = _cast(occ, free_sq, gx0, gy0, dx, dy, x, y, ux, uy, s_max)
            for q in range(k):
                j = near[q]
                ox = others[j, 0] - x
                oy = others[j, 1] - y
                c = ox * ox + oy * oy - r2
                if c <= 0.0:
                    continue  # the robot itself (or one it overlaps)
                b = ox * ux + oy * uy
                disc = b * b - c
                if b > 0.0 and disc >= 0.0:
                    t = b - math.sqrt(disc)
                    if t < d:
                        d = t
            out[i, a] = d
    return n * m


def scan(occupied: np.ndarray, grid, poses: np.ndarray, config: LidarConfig, *, others: np.ndarray | None = None,
         rng: np.random.Generator | int | None = None, free_sq: np.ndarray | None = None) -> np.ndarray:
    """One scan of every pose (n, 3) [x, y, theta] against the raster ``occupied`` (ny, nx) on
    ``grid``: ranges (n, beams), m, with the config's noise, clipped to [0, range_max_m]; a beam that
    meets nothing returns range_max_m exactly (no noise on a no-return). ``free_sq``:
    :func:`free_squares` of ``occupied``, computed once for many scans, lets the rays jump across
    open space."""
    rng = np.random.default_rng(rng)
    poses = np.ascontiguousarray(np.asarray(poses, float).reshape(-1, 3))
    occ = np.ascontiguousarray(np.asarray(occupied, np.uint8))
    others = np.zeros((0, 2)) if others is None or not config.see_robots else np.ascontiguousarray(others, float)
    out = np.empty((len(poses), config.beams))
    sq = np.zeros((0, 0), np.uint8) if free_sq is None else np.ascontiguousarray(free_sq, np.uint8)
    cast_rays(occ, sq, grid.origin_m[0], grid.origin_m[1], grid.cell_m[0], grid.cell_m[1], poses, config.angles(),
              config.range_max_m, others.reshape(-1, 2), config.robot_radius_m, out)
    miss = out >= config.range_max_m
    noisy = np.clip(out + config.range_std_m * rng.standard_normal(out.shape), 0.0, config.range_max_m)
    return np.where(miss, config.range_max_m, noisy)
