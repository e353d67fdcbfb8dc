"""Domains: a rectangle in metres with obstacles, the environments the swarm explores.

A :class:`Domain` is built from a built-in name (:func:`swarmmap.domains.catalogue.builtin`), from polygons and circles
(:func:`from_shapes`), or from an occupancy bitmap (:func:`from_bitmap`; the ROS-map and image
loaders in :mod:`swarmmap.io` use it). It answers vectorised "is this point free?" queries
(:meth:`Domain.is_free`), rasterises itself on any grid (:meth:`Domain.rasterize`) and reports its
true topology (:meth:`Domain.topology`) by connected-component labelling with
:mod:`scipy.ndimage`, independently of the persistent-homology code, so that tests and the
misclassification rate (MAE) of chapter 6 have a ground truth.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy import ndimage

from ..errors import DomainError, ParameterError
from ..grid import GridGeometry


@dataclass(frozen=True)
class Transmitter:
    """A radio beacon for RSSI localization (chapter 6, eq. 6.2: S = K * Pow * d^-alpha).

    Parameters
    ----------
    position_m : (x, y) in metres, world frame.
    power : transmitted power Pow_i (dimensionless scale of the received signal).
    gain : antenna/channel gain K_i (dimensionless).
    """

    position_m: tuple[float, float]
    power: float = 1.0
    gain: float = 1.0


@dataclass(frozen=True)
class Topology:
    """True topology of the free space: ``betti0`` its components, ``betti1`` its holes (obstacles
    off the boundary), from a rasterisation with cells of ``resolution_m``."""

    betti0: int
    betti1: int
    resolution_m: float

    def to_dict(self) -> dict:
        return {"betti0": self.betti0, "betti1": self.betti1, "resolution_m": self.resolution_m}


@dataclass(frozen=True, eq=False)
class Domain:
    """A rectangular region with obstacles.

    Parameters
    ----------
    origin_m : lower-left corner (x0, y0), metres.
    size_m : (width, height), metres.
    polygons : obstacle polygons, each an array (k, 2) of vertices in metres (world frame).
    circles : obstacle discs, each (cx, cy, r) in metres.
    bitmap : optional ``(GridGeometry, occupied)`` where ``occupied`` is a bool array (ny, nx),
        row 0 at the lowest y; the rectangle then equals the bitmap's extent.
    transmitters : radio beacons for RSSI scenarios (may lie outside the rectangle).
    name : label used in figures and summaries.
    """

    origin_m: tuple[float, float]
    size_m: tuple[float, float]
    polygons: tuple[np.ndarray, ...] = ()
    circles: tuple[tuple[float, float, float], ...] = ()
    bitmap: tuple[GridGeometry, np.ndarray] | None = None
    transmitters: tuple[Transmitter, ...] = ()
    name: str = "domain"
    description: str = ""

    @property
    def bounds_m(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax), metres."""
        x0, y0 = self.origin_m
        return (x0, x0 + self.size_m[0], y0, y0 + self.size_m[1])

    @property
    def n_obstacles(self) -> int:
        """Number of obstacle shapes given as geometry (bitmap obstacles are counted by :meth:`topology`)."""
        return len(self.polygons) + len(self.circles)

    def with_transmitters(self, transmitters) -> "Domain":
        """A copy of the domain carrying ``transmitters`` instead of its own."""
        return replace(self, transmitters=tuple(transmitters))

    def check_transmitters(self) -> None:
        """Refuse transmitter layouts RSSI localization cannot observe (thesis Lemma 1 / Theorem 6):
        fewer than two, one inside the rectangle, or two whose line crosses it.

        Raises :class:`~swarmmap.errors.ParameterError` naming ``transmitters``.
        """
        tx = self.transmitters
        if len(tx) < 2:
            raise ParameterError("transmitters", None, f"{len(tx)} given; expected at least two for RSSI localization")
        for k, t in enumerate(tx):
            if self.contains(np.asarray(t.position_m)):
                raise ParameterError(f"transmitters[{k}].position_m", list(t.position_m),
                                     f"a point outside the domain {list(self.bounds_m)}")
        if len(tx) == 2 and segment_hits_rectangle(tx[0].position_m, tx[1].position_m, self.bounds_m, infinite=True):
            raise ParameterError("transmitters", [list(t.position_m) for t in tx],
                                 "two transmitters whose line misses the domain (on the line RSSI localization is "
                                 "unobservable, thesis Lemma 1)")

    def contains(self, points_m) -> np.ndarray:
        """True where points (..., 2) lie in the closed rectangle."""
        p = np.asarray(points_m, dtype=float)
        xmin, xmax, ymin, ymax = self.bounds_m
        return (p[..., 0] >= xmin) & (p[..., 0] <= xmax) & (p[..., 1] >= ymin) & (p[..., 1] <= ymax)

    def is_free(self, points_m) -> np.ndarray:
        """True where points (..., 2) in metres are inside the rectangle and outside every obstacle.

        Points on a polygon edge may go either way (measure zero); the rectangle is closed.
        """
        p = np.asarray(points_m, dtype=float)
        shape = p.shape[:-1]
        p = p.reshape(-1, 2)  # flat, so that one point works too: ``free`` is assigned to below
        free = self.contains(p)
        for poly in self.polygons:
            # only the points in the polygon's bounding box (padded by far more than a rounding
            # error) are tested: outside it the crossing count is 0 or even, so the answer is the same
            v = np.asarray(poly, dtype=float)
            lo, hi = v.min(axis=0), v.max(axis=0)
            pad = 1e-9 * (1.0 + np.abs(v).max())
            px, py = p[:, 0], p[:, 1]
            near = free & (px >= lo[0] - pad) & (px <= hi[0] + pad) & (py >= lo[1] - pad) & (py <= hi[1] + pad)
            free[near] = ~points_in_polygon(p[near], v)
        for cx, cy, r in self.circles:
            free &= (p[..., 0] - cx) ** 2 + (p[..., 1] - cy) ** 2 > r * r
        if self.bitmap is not None:
            geom, occ = self.bitmap
            iy, ix, inside = geom.to_index(p, outside="mask")
            free &= inside & ~occ[iy, ix]
        return free.reshape(shape)

    def rasterize(self, grid: GridGeometry) -> np.ndarray:
        """Occupancy of ``grid``: bool array (ny, nx), True = obstacle or outside, sampled at cell centres.

        Without polygons or circles, the rectangle's and the bitmap's tests at a cell centre depend
        on its x and on its y apart, so they are made per column and per row and combined: the cells
        of :meth:`is_free` at the centres, in a fraction of the time on fine grids (the 0.02 m
        sensing raster of a 90 m x 80 m plan holds 18 million cells)."""
        if self.polygons or self.circles:
            return ~self.is_free(grid.centres())
        x, y = grid.x_centres(), grid.y_centres()
        xmin, xmax, ymin, ymax = self.bounds_m
        free = ((y >= ymin) & (y <= ymax))[:, None] & ((x >= xmin) & (x <= xmax))[None, :]
        if self.bitmap is not None:
            geom, occ = self.bitmap
            _, ix, x_in = geom.to_index(np.column_stack([x, np.full_like(x, geom.origin_m[1])]), outside="mask")
            iy, _, y_in = geom.to_index(np.column_stack([np.full_like(y, geom.origin_m[0]), y]), outside="mask")
            free &= (y_in[:, None] & x_in[None, :]) & ~occ[np.ix_(iy, ix)]
        return ~free

    def default_grid(self, *, max_cells: int = 500) -> GridGeometry:
        """A grid over the rectangle: the bitmap's own grid, or square cells with at most ``max_cells`` per side."""
        if self.bitmap is not None:
            return self.bitmap[0]
        return GridGeometry.covering(self.origin_m, self.size_m, max(self.size_m) / max_cells)

    def topology(self, grid: GridGeometry | None = None) -> Topology:
        """True number of free-space components and holes, by labelling a rasterisation.

        Free cells are labelled with 4-connectivity, obstacle cells with 8-connectivity (the
        complementary pair of digital topology, so that a free path never squeezes between two
        diagonally touching obstacle cells). A hole is an obstacle component that does not touch
        the domain boundary; the grid is padded with one obstacle ring that stands for the walls.
        """
        grid = grid or self.default_grid()
        occ = self.rasterize(grid)
        return topology_of_occupancy(occ, resolution_m=min(grid.cell_m))


def topology_of_occupancy(occupied: np.ndarray, *, resolution_m: float = float("nan")) -> Topology:
    """Components of the free cells (4-connected) and holes (8-connected obstacle sets off the border).

    Parameters
    ----------
    occupied : bool array (ny, nx), True = obstacle.
    """
    occ = np.asarray(occupied, dtype=bool)
    _, n_free = ndimage.label(~occ, structure=ndimage.generate_binary_structure(2, 1))
    padded = np.pad(occ, 1, constant_values=True)
    labels, n_obst = ndimage.label(padded, structure=ndimage.generate_binary_structure(2, 2))
    border = labels[0, 0]  # the padding ring is one component containing every wall-touching obstacle
    holes = n_obst - (1 if border else 0)
    return Topology(betti0=int(n_free), betti1=int(holes), resolution_m=float(resolution_m))


def points_in_polygon(points_m, vertices_m) -> np.ndarray:
    """Even-odd (crossing-number) point-in-polygon test, vectorised over points.

    Written by hand: matplotlib.path does this but plotting libraries stay in :mod:`swarmmap.viz`,
    and shapely would be a heavy dependency for a dozen lines of numpy.

    Parameters
    ----------
    points_m : (..., 2) query points.
    vertices_m : (k, 2) polygon vertices, either orientation, not closed.
    """
    p = np.asarray(points_m, dtype=float)
    v = np.asarray(vertices_m, dtype=float)
    x = p[..., 0][..., None]
    y = p[..., 1][..., None]
    x1, y1 = v[:, 0], v[:, 1]
    x2, y2 = np.roll(x1, -1), np.roll(y1, -1)
    straddles = (y1 > y) != (y2 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
    crossings = straddles & (x < x_cross)
    return (np.count_nonzero(crossings, axis=-1) % 2) == 1


def segment_hits_rectangle(a_m, b_m, bounds_m, *, infinite: bool = False) -> bool:
    """Whether segment (or, with ``infinite``, the whole line) a-b meets the closed rectangle.

    Liang-Barsky clipping; used to check transmitter layouts (thesis Lemma 1: on the line through
    two transmitters the RSSI position is unobservable).
    """
    (ax, ay), (bx, by) = np.asarray(a_m, float), np.asarray(b_m, float)
    xmin, xmax, ymin, ymax = bounds_m
    dx, dy = bx - ax, by - ay
    t0, t1 = (-np.inf, np.inf) if infinite else (0.0, 1.0)
    for p, q in ((-dx, ax - xmin), (dx, xmax - ax), (-dy, ay - ymin), (dy, ymax - ay)):
        if p == 0:
            if q < 0:
                return False
            continue
        t = q / p
        if p < 0:
            t0 = max(t0, t)
        else:
            t1 = min(t1, t)
        if t0 > t1:
            return False
    return True


# ----------------------------------------------------------------------------------------------
# Constructors
# ----------------------------------------------------------------------------------------------

def from_shapes(
    size_m,
    *,
    obstacles=(),
    circles=(),
    origin_m=(0.0, 0.0),
    transmitters=(),
    name: str = "polygons",
    description: str = "",
) -> Domain:
    """A domain from polygons and circles given relative to its lower-left corner.

    Parameters
    ----------
    size_m : (width, height), metres.
    obstacles : sequence of polygons, each a sequence of at least three (x, y) vertices in metres
        measured from the lower-left corner.
    circles : sequence of (cx, cy, r) in metres from the lower-left corner.
    origin_m : world coordinates of the lower-left corner.
    """
    w, h = (float(s) for s in size_m)
    if not (w > 0 and h > 0 and np.isfinite(w) and np.isfinite(h)):
        raise DomainError(f"size_m = {list(size_m)!r}: expected two positive lengths in metres")
    ox, oy = float(origin_m[0]), float(origin_m[1])
    polys = []
    for i, poly in enumerate(obstacles):
        v = np.asarray(poly, dtype=float)
        if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 3 or not np.all(np.isfinite(v)):
            raise DomainError(f"obstacles[{i}] = {poly!r}: expected at least three [x, y] vertices in metres")
        if np.any(v < 0) or np.any(v[:, 0] > w) or np.any(v[:, 1] > h):
            raise DomainError(f"obstacles[{i}] has a vertex outside the {w:g} x {h:g} m domain")
        if abs(_signed_area(v)) <= 0:
            raise DomainError(f"obstacles[{i}] = {poly!r}: the polygon has zero area")
        polys.append(v + [ox, oy])
    circs = []
    for i, c in enumerate(circles):
        c = tuple(float(t) for t in c)
        if len(c) != 3 or not c[2] > 0:
            raise DomainError(f"circles[{i}] = {list(c)!r}: expected [cx, cy, r] with r > 0 in metres")
        cx, cy, r = c
        if cx < 0 or cy < 0 or cx > w or cy > h:
            raise DomainError(f"circles[{i}] centre ({cx:g}, {cy:g}) is outside the {w:g} x {h:g} m domain")
        circs.append((cx + ox, cy + oy, r))
    return Domain(
        origin_m=(ox, oy), size_m=(w, h), polygons=tuple(polys), circles=tuple(circs),
        transmitters=tuple(transmitters), name=name, description=description,
    )


def from_bitmap(grid: GridGeometry, occupied: np.ndarray, *, name: str = "bitmap", description: str = "",
                transmitters=()) -> Domain:
    """A domain whose obstacles are the True cells of ``occupied`` (ny, nx), row 0 at the lowest y."""
    occ = np.asarray(occupied, dtype=bool)
    if occ.shape != grid.shape:
        raise DomainError(f"bitmap shape {occ.shape} does not match grid shape {grid.shape}")
    occ = occ.copy()
    occ.setflags(write=False)
    return Domain(origin_m=grid.origin_m, size_m=grid.size_m, bitmap=(grid, occ), name=name,
                  description=description, transmitters=tuple(transmitters))


def _signed_area(v: np.ndarray) -> float:
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
