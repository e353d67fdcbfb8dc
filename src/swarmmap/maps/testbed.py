"""Random domains with known topology: a test bed nobody tuned for.

The thesis's own domains are few and their obstacles large against the localization error; a
counting rule tuned on them may fail on the first domain a user draws. :func:`random_domain`
draws square domains with 0-n obstacles of several kinds (rotated rectangles, triangles, regular
polygons, discs, non-convex L-shapes and thin walls), each of a given thickness (the diameter of
its largest inscribed disc: how deep its interior lies from the free space), kept
apart from each other and from the outer walls by at least a given gap. Each obstacle lies inside
its bounding disc and the discs are separated by the gap, so by construction every obstacle is one
hole of the free space: :attr:`RandomDomain.betti1` is the number of obstacles, independently of
any map (the tests check it against :meth:`swarmmap.domains.domain.Domain.topology`).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy import ndimage

from .. import domains as dm
from ..errors import ParameterError
from ..grid import GridGeometry

ObstacleKind = Literal["rectangle", "triangle", "polygon", "disc", "l-shape", "wall"]
OBSTACLE_KINDS: tuple[str, ...] = ("rectangle", "triangle", "polygon", "disc", "l-shape", "wall")


@dataclass(frozen=True, eq=False)
class RandomDomain:
    """A drawn domain, its obstacles' kinds and thicknesses (m), and its true Betti numbers."""

    domain: dm.Domain
    kinds: tuple[str, ...]
    widths_m: tuple[float, ...]

    @property
    def betti0(self) -> int:
        return 1

    @property
    def betti1(self) -> int:
        return len(self.kinds)


def _rotate(points: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return points @ np.array([[c, -s], [s, c]]).T


def _shape(kind: str, width: float, rng: np.random.Generator) -> tuple[np.ndarray | None, float]:
    """One obstacle centred at the origin whose largest inscribed disc has diameter ``width`` (its
    thickness): (polygon vertices or None for a disc, the radius of its bounding disc)."""
    if kind == "disc":
        return None, width / 2
    if kind == "rectangle":
        a, b = width / 2, width * rng.uniform(1.0, 2.0) / 2
        pts = np.array([[-b, -a], [b, -a], [b, a], [-b, a]])
    elif kind == "wall":  # long and thin: thickness width, length 4-8 times that
        a, b = width / 2, width * rng.uniform(4.0, 8.0) / 2
        pts = np.array([[-b, -a], [b, -a], [b, a], [-b, a]])
    elif kind == "triangle":  # equilateral: the inscribed disc's radius is half the circumradius
        r = width
        pts = r * np.array([[np.cos(t), np.sin(t)] for t in np.pi / 2 + np.arange(3) * 2 * np.pi / 3])
    elif kind == "polygon":  # a regular k-gon, thickness = twice the inradius
        k = int(rng.integers(5, 9))
        r = width / 2 / np.cos(np.pi / k)
        pts = r * np.array([[np.cos(t), np.sin(t)] for t in np.arange(k) * 2 * np.pi / k])
    elif kind == "l-shape":
        # arms of thickness t, 2-3 t long; the corner's inscribed disc has radius sqrt 2 t / (1 + sqrt 2)
        t = width * (1.0 + np.sqrt(2.0)) / (2.0 * np.sqrt(2.0))
        arm = t * rng.uniform(2.0, 3.0)
        pts = np.array([[0, 0], [arm, 0], [arm, t], [t, t], [t, arm], [0, arm]], float)
        pts -= pts.mean(axis=0)
    else:
        raise ParameterError("kinds", kind, "one of " + ", ".join(OBSTACLE_KINDS))
    pts = _rotate(pts, rng.uniform(0, 2 * np.pi))
    return pts, float(np.linalg.norm(pts, axis=1).max())


def random_domain(rng: np.random.Generator | int | None = None, *, obstacles: int | tuple[int, int] = (1, 5),
                  size_m: float = 2.0, width_m: tuple[float, float] = (0.2, 0.45), gap_m: float = 0.25,
                  wall_gap_m: float | None = None, kinds=OBSTACLE_KINDS, max_tries: int = 2000) -> RandomDomain:
    """A square domain of side ``size_m`` with random obstacles of known topology.

    Parameters
    ----------
    rng : the stream (or seed) every choice is drawn from.
    obstacles : the number of obstacles, or an inclusive range to draw it from.
    width_m : the range the obstacles' thickness (inscribed-disc diameter) is drawn from, m.
    gap_m : the least free distance between two obstacles' bounding discs, m.
    wall_gap_m : the least free distance to the outer walls, m (default ``gap_m``; smaller puts
        obstacles near the walls).
    kinds : the obstacle kinds to draw from (:data:`OBSTACLE_KINDS`).
    max_tries : placements tried before giving up with fewer obstacles than drawn.

    Returns
    -------
    RandomDomain with the domain (the thesis's two RSSI transmitters below it) and the obstacles
    actually placed.
    """
    rng = np.random.default_rng(rng)
    lo_w, hi_w = width_m
    if not 0 < lo_w <= hi_w:
        raise ParameterError("width_m", list(width_m), "0 < min <= max, metres")
    if gap_m <= 0:
        raise ParameterError("gap_m", gap_m, "a positive gap in metres (a zero gap could join two obstacles)")
    wall_gap = gap_m if wall_gap_m is None else wall_gap_m
    if wall_gap <= 0:
        raise ParameterError("wall_gap_m", wall_gap_m, "a positive gap in metres (an obstacle on a wall is no hole)")
    n = int(rng.integers(obstacles[0], obstacles[1] + 1)) if isinstance(obstacles, tuple) else int(obstacles)
    polys, discs, placed_kinds, widths, placed = [], [], [], [], []
    for _ in range(max_tries):
        if len(placed) == n:
            break
        kind = str(rng.choice(list(kinds)))
        width = float(rng.uniform(lo_w, hi_w))
        pts, radius = _shape(kind, width, rng)
        margin = wall_gap + radius
        if size_m - 2 * margin <= 0:
            continue
        centre = rng.uniform(margin, size_m - margin, 2)
        if any(np.linalg.norm(centre - c) < radius + r + gap_m for c, r in placed):
            continue
        placed.append((centre, radius))
        placed_kinds.append(kind)
        widths.append(width)
        if pts is None:
            discs.append((float(centre[0]), float(centre[1]), radius))
        else:
            polys.append((pts + centre).tolist())
    d = dm.from_shapes((size_m, size_m), obstacles=polys, circles=discs, name="random",
                       description=f"{len(placed)} random obstacles", transmitters=dm.thesis_transmitters(size_m))
    return RandomDomain(domain=d, kinds=tuple(placed_kinds), widths_m=tuple(widths))


def true_clearance(domain: dm.Domain, *, cell_m: float = 0.005) -> tuple[GridGeometry, np.ndarray]:
    """The true clearance of a domain on a fine raster: (grid, (ny, nx) distance in m from each cell
    centre to the nearest obstacle or outer wall, negative inside obstacles), by scipy's exact
    Euclidean distance transform. For measuring routes planned on an estimated map."""
    grid = GridGeometry.covering(domain.origin_m, domain.size_m, cell_m)
    occ = domain.rasterize(grid)
    outside = ndimage.distance_transform_edt(np.pad(~occ, 1, constant_values=False), sampling=cell_m)[1:-1, 1:-1]
    inside = ndimage.distance_transform_edt(occ, sampling=cell_m)
    return grid, np.where(occ, -inside, outside)


def boundary_error(occupied: np.ndarray, grid: GridGeometry, domain: dm.Domain) -> float:
    """How far (m) a true obstacle of ``domain`` reaches past the estimated obstacles ``occupied``
    (ny, nx) on ``grid``: the largest distance from a true obstacle cell to the nearest estimated
    obstacle or the outside. A route that keeps C from the estimated obstacles keeps at least C minus
    this from the true ones."""
    truth = domain.rasterize(grid)
    est = np.pad(np.asarray(occupied, bool), 1, constant_values=True)
    d = ndimage.distance_transform_edt(~est, sampling=(grid.cell_m[1], grid.cell_m[0]))[1:-1, 1:-1]
    return float(d[truth].max()) if truth.any() else 0.0


def visited_topology(log, occupied: np.ndarray, grid: GridGeometry, *, step_m: float) -> dm.Topology:
    """The topology of the free space a simulated swarm truly visited: what a count from its log can
    at best recover.

    ``occupied`` is the true occupancy on ``grid`` (``domain.rasterize(grid)``, the raster the
    metric map's error is taken against). A free cell is visited when it lies within (``step_m`` + a cell's
    diagonal) / 2 of a cell that holds a true position of ``log`` (a PoseLog or PoseLogFile with
    truth, read chunk by chunk): with ``step_m`` the distance a robot moves between two samples,
    a robot's consecutive samples then join into its path. ``betti0`` counts the visited free
    cells' 4-connected components, ``betti1`` the bounded components of the rest that hold a true
    obstacle: two obstacles whose gap no robot crossed end to end are one hole, and a pocket of
    free space nobody entered is none. Where this differs from
    :meth:`~swarmmap.domains.domain.Domain.topology`, the data, not the counting rule, decide the count.
    """
    if not log.has_truth:
        raise ParameterError("log", "a PoseLog without true_x/true_y", "a simulated log with true positions")
    truth = np.asarray(occupied, bool)
    hit = np.zeros(grid.shape, bool)
    for c in log.chunks(columns=("true_x", "true_y")):
        iy, ix, inside = grid.to_index(np.column_stack([c["true_x"], c["true_y"]]), outside="mask")
        hit[iy[inside], ix[inside]] = True
    radius = 0.5 * (step_m + float(np.hypot(*grid.cell_m)))
    # cells within that radius of a visited cell: scipy's exact distance transform of the unvisited cells
    near = ndimage.distance_transform_edt(~hit, sampling=(grid.cell_m[1], grid.cell_m[0])) <= radius
    visited = near & ~truth
    _, b0 = ndimage.label(visited, structure=ndimage.generate_binary_structure(2, 1))
    rest, _ = ndimage.label(np.pad(~visited, 1, constant_values=True), structure=ndimage.generate_binary_structure(2, 2))
    holes = set(np.unique(rest[1:-1, 1:-1][truth]).tolist()) - {0, int(rest[0, 0])}
    return dm.Topology(betti0=int(b0), betti1=len(holes), resolution_m=min(grid.cell_m))
