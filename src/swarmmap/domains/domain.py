"""Domains: a rectangle in metres with obstacles, the environments the swarm explores.

A :class:`Domain` is built from a built-in name (:func:`builtin`), from polygons and circles
(:func:`from_shapes`), or from an occupancy bitmap (:func:`from_bitmap`; the ROS-map and image
loaders in :mod:`swarmmap.io` use it). It answers vectorised "is this point free?" queries
(:meth:`Domain.is_free`), rasterises itself on any grid (:meth:`Domain.rasterize`) and reports its
true topology (:meth:`Domain.topology`) by connected-component labelling with
:mod:`scipy.ndimage`, independently of the persistent-homology code, so that tests and the
misclassification rate (MAE) of chapter 6 have a ground truth.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable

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
        free = self.contains(p)
        for poly in self.polygons:
            free &= ~points_in_polygon(p, poly)
        for cx, cy, r in self.circles:
            free &= (p[..., 0] - cx) ** 2 + (p[..., 1] - cy) ** 2 > r * r
        if self.bitmap is not None:
            geom, occ = self.bitmap
            iy, ix, inside = geom.to_index(p, outside="mask")
            free &= inside & ~occ[iy, ix]
        return free

    def rasterize(self, grid: GridGeometry) -> np.ndarray:
        """Occupancy of ``grid``: bool array (ny, nx), True = obstacle or outside, sampled at cell centres."""
        return ~self.is_free(grid.centres())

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


def _rect(x0, x1, y0, y1):
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def _rotated_rect(cx, cy, w, h, deg):
    a = np.deg2rad(deg)
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    corners = np.array(_rect(-w / 2, w / 2, -h / 2, h / 2)) @ rot.T + [cx, cy]
    return corners.tolist()


def _hexagon(cx, cy, r):
    a = np.deg2rad(np.arange(6) * 60.0 + 30.0)
    return np.stack([cx + r * np.cos(a), cy + r * np.sin(a)], axis=1).tolist()


def thesis_transmitters(scale: float) -> tuple[Transmitter, ...]:
    # Two beacons below the domain, on the line y = -0.5 * size: it misses the domain (Lemma 1),
    # and stays far enough from it that the two signal gradients are never nearly parallel inside.
    return (Transmitter((-0.5 * scale, -0.5 * scale)), Transmitter((1.5 * scale, -0.5 * scale)))


@dataclass(frozen=True)
class BuiltinSpec:
    """A catalogue entry: how to build the domain, what it stands for and its stated topology."""

    make: Callable[[], Domain] = field(repr=False)
    figure: str
    betti0: int
    betti1: int


def _b(name, size, obstacles=(), circles=(), *, description, transmitters=True):
    def make():
        tx = thesis_transmitters(size) if transmitters else ()
        return from_shapes((size, size), obstacles=obstacles, circles=circles, name=name,
                           description=description, transmitters=tx)
    return make


def _generated(name, kind, seed, size):
    def make():
        return replace(generate(kind, seed=seed, size_m=size), name=name, transmitters=thesis_transmitters(max(size)))
    return make


GENERATORS: tuple[str, ...] = ("cave", "office")
"""The domain generators of :func:`generate` (``[domain] generator``)."""


def generate(kind: str, *, seed: int, size_m: tuple[float, float]) -> Domain:
    """A generated chapter-7 environment: ``"cave"`` (:func:`swarmmap.domains.generated.cave`) or
    ``"office"`` (:func:`swarmmap.domains.generated.office`) of ``size_m`` from ``seed``."""
    from . import generated as environments

    if kind not in GENERATORS:
        raise ParameterError("generator", kind, "one of " + ", ".join(GENERATORS))
    make = environments.cave if kind == "cave" else environments.office
    grid, occ, description = make(np.random.default_rng(seed), size_m=tuple(float(v) for v in size_m))
    return from_bitmap(grid, occ, name=kind, description=description)


BUILTINS: dict[str, BuiltinSpec] = {
    "empty": BuiltinSpec(_b("empty", 2.0, description="2 m x 2 m, no obstacle"), "Fig. 6.2", 1, 0),
    "one-obstacle": BuiltinSpec(_b(
        "one-obstacle", 2.0, [_rect(0.7, 1.3, 0.7, 1.3)],
        description="2 m x 2 m, one central 0.6 m square"), "Figs. 4.2, 5.4a", 1, 1),
    "two-obstacles": BuiltinSpec(_b(
        "two-obstacles", 2.0, [_rect(0.35, 0.85, 0.6, 1.4), _rect(1.15, 1.65, 0.6, 1.4)],
        description="2 m x 2 m, two 0.5 m x 0.8 m blocks (thesis section 5.7)"), "Figs. 4.2, 5.4b", 1, 2),
    "three-obstacles": BuiltinSpec(_b(
        "three-obstacles", 2.0,
        [_rect(0.3, 0.8, 1.2, 1.7), [(1.2, 1.2), (1.7, 1.2), (1.45, 1.7)], _rect(0.5, 1.5, 0.3, 0.7)],
        description="2 m x 2 m, a square, a triangle and a bar"), "Figs. 4.2, 5.4c", 1, 3),
    "four-obstacles": BuiltinSpec(_b(
        "four-obstacles", 2.0,
        [_rect(0.375, 0.825, 0.375, 0.825), [(1.175, 0.375), (1.625, 0.375), (1.4, 0.825)],
         _hexagon(0.6, 1.4, 0.24), _rotated_rect(1.4, 1.4, 0.4, 0.3, 30.0)],
        description="2 m x 2 m, four convex blocks (square, triangle, hexagon, tilted bar)"),
        "Figs. 4.2, 5.4d, 6.2", 1, 4),
    "five-small-squares": BuiltinSpec(_b(
        "five-small-squares", 2.0,
        [_rect(cx - 0.02, cx + 0.02, cy - 0.02, cy + 0.02)
         for cx, cy in ((0.5, 0.5), (1.5, 0.5), (1.0, 1.0), (0.5, 1.5), (1.5, 1.5))],
        description="2 m x 2 m, five 4 cm squares"), "Fig. 6.14", 1, 5),
    "complex-20m": BuiltinSpec(_b(
        "complex-20m", 20.0,
        [_rect(6.0, 9.8, 7.0, 13.0), _rect(10.2, 14.0, 7.0, 13.0), _rect(2.0, 5.0, 2.0, 4.0),
         _rect(14.0, 18.0, 15.0, 18.0), [(13.0, 2.0), (18.0, 2.0), (16.0, 5.0)]],
        circles=[(4.0, 15.0, 1.5)],
        description="20 m x 20 m, six obstacles, a 0.4 m gap between the two central blocks"),
        "Figs. 5.9, 6.8", 1, 6),
    # Chapter 7: the environments the swarm explores (section 7.6), generated (swarmmap.domains.generated).
    "plain-16m": BuiltinSpec(_b("plain-16m", 16.0, description="16 m x 16 m, no obstacle (the thesis's plain box)"),
                             "Figs. 7.8-7.9", 1, 0),
    "cave-16m": BuiltinSpec(_generated("cave-16m", "cave", 1, (16.0, 16.0)), "Figs. 7.4, 7.8-7.9 (the Stage cave's size)", 1, 6),
    "office-40x30m": BuiltinSpec(_generated("office-40x30m", "office", 1, (40.0, 30.0)),
                                 "Figs. 7.4, 7.8-7.9 (the Autonomy Lab's size)", 1, 16),
    # Chapter 3: 1 m x 1 m features mapped by PDE inversion.
    "rectangle": BuiltinSpec(_b(
        "rectangle", 1.0, [_rect(0.3, 0.7, 0.4, 0.6)], description="1 m x 1 m, 0.4 m x 0.2 m rectangle"),
        "Fig. 3.2", 1, 1),
    "inclined-rectangle": BuiltinSpec(_b(
        "inclined-rectangle", 1.0, [_rotated_rect(0.5, 0.5, 0.4, 0.2, 30.0)],
        description="1 m x 1 m, the rectangle rotated by 30 degrees"), "Fig. 3.3", 1, 1),
    "triangle": BuiltinSpec(_b(
        "triangle", 1.0, [[(0.3, 0.3), (0.7, 0.3), (0.5, 0.7)]], description="1 m x 1 m, a triangle"),
        "Fig. 3.4", 1, 1),
    "small-triangle": BuiltinSpec(_b(
        "small-triangle", 1.0, [[(0.45, 0.45), (0.6, 0.45), (0.525, 0.6)]],
        description="1 m x 1 m, a 0.15 m triangle"), "Fig. 3.5", 1, 1),
    "center-square": BuiltinSpec(_b(
        "center-square", 1.0, [_rect(0.4, 0.6, 0.4, 0.6)], description="1 m x 1 m, central 0.2 m square"),
        "Figs. 3.6-3.7", 1, 1),
    "corner-square": BuiltinSpec(_b(
        "corner-square", 1.0, [_rect(0.7, 0.9, 0.7, 0.9)], description="1 m x 1 m, 0.2 m square near a corner"),
        "Fig. 3.8", 1, 1),
    "l-shape": BuiltinSpec(_b(
        "l-shape", 1.0, [[(0.3, 0.3), (0.7, 0.3), (0.7, 0.45), (0.45, 0.45), (0.45, 0.7), (0.3, 0.7)]],
        description="1 m x 1 m, an L-shaped obstacle"), "Fig. 3.9", 1, 1),
}


def builtin(name: str) -> Domain:
    """The built-in domain ``name`` (see :data:`BUILTINS` or ``swarmmap domains``)."""
    try:
        return BUILTINS[name].make()
    except KeyError:
        raise DomainError(f"domain {name!r} is not built in: expected one of {', '.join(BUILTINS)}") from None
