"""Generated chapter-7 environments: cave-like and office-like floor plans (thesis section 7.6).

The thesis explores Stage's cave (16 m x 16 m), Autonomy Lab (40 m x 30 m) and Freiburg
(90 m x 80 m) floor plans. These generators give floor plans of the same kinds on any machine, from
a seed, as rasters; :func:`swarmmap.domains.catalogue.generate` makes them domains, whose topology is exact
(:meth:`swarmmap.domains.domain.Domain.topology` labels the raster itself).
"""
from __future__ import annotations

import numpy as np
from scipy import ndimage

from ..errors import ParameterError
from ..grid import GridGeometry
def cave(rng: np.random.Generator | int | None = None, *, size_m: tuple[float, float] = (16.0, 16.0),
                cell_m: float = 0.05, feature_m: float = 0.6, rock_fraction: float = 0.4,
                wall_m: float = 1.0) -> tuple[GridGeometry, np.ndarray, str]:
    """A cave-like domain: smoothed Gaussian noise (scipy.ndimage.gaussian_filter, scale
    ``feature_m``) thresholded so that about ``rock_fraction`` of the cells are rock, denser
    within ``wall_m`` of the outer walls, and every free pocket but the largest filled, so the free
    space is one component (b0 = 1); the rock islands inside it are its holes. Returns (grid,
    occupied (ny, nx) bool, a description).

    Parameters
    ----------
    rng : the stream (or seed) of the noise.
    size_m : (width, height), m.
    cell_m : the raster's cell, m.
    feature_m : the noise's smoothing scale (the width of passages and pillars), m.
    rock_fraction : the share of rock before the pockets are filled, in (0, 1).
    wall_m : within this distance of the outer walls rock becomes more likely (a rough wall), m.
    """
    rng = np.random.default_rng(rng)
    if not 0.0 < rock_fraction < 1.0:
        raise ParameterError("rock_fraction", rock_fraction, "a fraction in (0, 1)")
    grid = GridGeometry.covering((0.0, 0.0), size_m, cell_m)
    field = ndimage.gaussian_filter(rng.standard_normal(grid.shape), feature_m / cell_m, mode="reflect")
    field /= field.std()
    cy, cx = grid.centres()[..., 1], grid.centres()[..., 0]
    edge = np.minimum.reduce([cx, size_m[0] - cx, cy, size_m[1] - cy])
    field += 2.0 * np.clip(1.0 - edge / wall_m, 0.0, None)  # rougher, thicker rock along the walls
    rock = field > np.quantile(field, 1.0 - rock_fraction)
    labels, n = ndimage.label(~rock, structure=ndimage.generate_binary_structure(2, 1))
    if n == 0:
        raise ParameterError("rock_fraction", rock_fraction, "a fraction that leaves free space")
    largest = 1 + int(np.argmax(ndimage.sum_labels(np.ones(grid.shape), labels, np.arange(1, n + 1))))
    return grid, labels != largest, f"{size_m[0]:g} m x {size_m[1]:g} m generated cave"


def office(rng: np.random.Generator | int | None = None, *, size_m: tuple[float, float] = (40.0, 30.0),
                  cell_m: float = 0.05, corridor_m: float = 2.0, room_m: tuple[float, float] = (3.5, 6.0),
                  wall_m: float = 0.15, door_m: float = 1.0, furniture: float = 0.5) -> tuple[GridGeometry, np.ndarray, str]:
    """An office-like domain: a ring corridor, rooms between it and the outer walls (top and bottom)
    and a block of rooms inside it (two rows), every room with a door onto the corridor, some with a
    free-standing desk. The inner block is one hole (b1), each desk another; the outer rooms' walls
    touch the outer walls and are no holes. Returns (grid, occupied (ny, nx) bool, a description).

    Parameters
    ----------
    rng : the stream (or seed) of the room widths, door positions and desks.
    size_m : (width, height), m; the height holds two bands of outer rooms, two corridors and the block.
    cell_m : the raster's cell, m.
    corridor_m, wall_m, door_m : corridor width, wall thickness and door width, m.
    room_m : the range room widths are drawn from, m.
    furniture : the chance that a room holds a desk (1.2 m x 0.6 m, at its centre).
    """
    rng = np.random.default_rng(rng)
    w, h = (float(v) for v in size_m)
    band = (h - 2 * corridor_m) / 4.0  # outer band depth = half the block's depth
    if band < 2.0 or w < 2 * corridor_m + room_m[1]:
        raise ParameterError("size_m", list(size_m), "an office of at least "
                             f"{2 * corridor_m + room_m[1]:g} m x {2 * corridor_m + 8:g} m")
    grid = GridGeometry.covering((0.0, 0.0), size_m, cell_m)
    xy = grid.centres()
    xs, ys = xy[0, :, 0], xy[:, 0, 1]
    occ = np.zeros(grid.shape, bool)

    def box(x0, x1, y0, y1):  # the cells whose centres lie in [x0, x1) x [y0, y1), as slices
        return (slice(np.searchsorted(ys, y0), np.searchsorted(ys, y1)),
                slice(np.searchsorted(xs, x0), np.searchsorted(xs, x1)))

    def splits(x0, x1):
        edges = [x0]
        while x1 - edges[-1] > room_m[1]:
            edges.append(edges[-1] + rng.uniform(*room_m))
        if x1 - edges[-1] < room_m[0] and len(edges) > 1:
            edges.pop()
        return edges[1:] + [x1]

    rooms = []  # (x0, x1, y0, y1, the side whose wall has the door: y of that wall)
    y_lo, y_hi = band, h - band  # the ring corridor's outer edges
    ix0, ix1, iy0, iy1 = corridor_m, w - corridor_m, band + corridor_m, h - band - corridor_m
    iym = 0.5 * (iy0 + iy1)
    for y0, y1, door_y, x0, x1 in ((0.0, y_lo, y_lo, 0.0, w), (y_hi, h, y_hi, 0.0, w),
                                   (iy0, iym, iy0, ix0, ix1), (iym, iy1, iy1, ix0, ix1)):
        left = x0
        for right in splits(x0, x1):
            rooms.append((left, right, y0, y1, door_y))
            left = right
    half = 0.5 * wall_m
    for x0, x1, y0, y1, door_y in rooms:  # walls on every room edge that is not the outer wall
        for a, b, c, d in ((x0 - half, x0 + half, y0, y1), (x1 - half, x1 + half, y0, y1),
                           (x0, x1, y0 - half, y0 + half), (x0, x1, y1 - half, y1 + half)):
            if not (b <= 0 or a >= w or d <= 0 or c >= h):
                occ[box(a - half if a > 0 else a, b + half if b < w else b, c, d)] = True
    for x0, x1, y0, y1, door_y in rooms:
        lo, hi = x0 + wall_m + 0.3, x1 - wall_m - 0.3 - door_m
        at = rng.uniform(lo, hi) if hi > lo else 0.5 * (x0 + x1 - door_m)
        occ[box(at, at + door_m, door_y - wall_m, door_y + wall_m)] = False
        if rng.random() < furniture and x1 - x0 >= 2.5 and y1 - y0 >= 2.5:
            cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
            occ[box(cx - 0.6, cx + 0.6, cy - 0.3, cy + 0.3)] = True
    block = box(ix0 - half, ix1 + half, iy0 - half, iy1 + half)  # inside the corridor's band
    kept = occ[block].copy()
    occ[box(0.0, w, y_lo + half, y_hi - half)] = False  # the corridor
    occ[block] = kept
    return grid, occ, f"{w:g} m x {h:g} m generated office: {len(rooms)} rooms, a ring corridor"
