"""Maps against the truth of a simulated run: the true clearance of a domain, how far a true
obstacle reaches past the estimated ones, and the topology of the free space the swarm truly
visited (what a count from its log can at best recover)."""
from __future__ import annotations

import numpy as np
from scipy import ndimage

from ..domains import domain as dm
from ..errors import ParameterError
from ..grid import GridGeometry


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
