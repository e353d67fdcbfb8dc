"""The collision map the simulator moves robots on: a conservative occupancy bitmap of a domain."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ..domains.domain import Domain
from ..grid import GridGeometry
from .config import SwarmConfig
from .kernels import COARSE_SHIFT


COARSE_BLOCK = 1 << COARSE_SHIFT  # cells per side of a block of :attr:`CollisionMap.coarse_clearance`


@dataclass(frozen=True, eq=False)
class CollisionMap:
    """Occupancy used for collision checks: ``blocked[iy, ix]`` (uint8), True = robots may not enter.

    For bitmap domains it is the bitmap itself (exact). For polygon/circle domains each cell is
    blocked if its centre or any corner lies in an obstacle, then dilated by one cell, so every
    unblocked cell lies entirely in free space: a robot whose whole path stays in unblocked cells
    never touches an obstacle of width at least one cell (thinner ones could slip between samples).
    """

    grid: GridGeometry
    blocked: np.ndarray

    @property
    def clearance(self) -> np.ndarray:
        """A lower bound of the distance from each cell centre to the nearest blocked cell or the
        outside, in whole cells of the shorter side.

        uint8 (ny, nx), saturating at 255; 0 exactly where blocked. The motion kernel reads only
        this array: it skips the per-sample path check where the clearance exceeds the move, so
        any lower bound gives the same moves. Computed once with scipy's chessboard distance
        transform, the grid padded with a blocked ring for the walls: a blocked cell i cells
        across and j up lies at least max(|i|, |j|) shorter sides away. It is several times faster
        than the exact Euclidean transform on large grids, with the same PoseLogs
        (docs/notes/simulator-speed.md). Blocked cells get 0 from it, free ones at least 1.
        """
        cached = self.__dict__.get("_clearance")
        if cached is None:
            padded = np.pad(self.blocked == 0, 1, constant_values=False)
            steps = ndimage.distance_transform_cdt(padded, metric="chessboard")[1:-1, 1:-1]
            cached = np.ascontiguousarray(np.minimum(steps, 255).astype(np.uint8))
            object.__setattr__(self, "_clearance", cached)
        return cached

    @property
    def coarse_clearance(self) -> np.ndarray:
        """:attr:`clearance` min-pooled over blocks of 8 x 8 cells (uint8, cells of the fine grid).

        A lower bound of the clearance anywhere in the block, small enough to stay in cache:
        the kernel's fast path reads it, and the fine map only near obstacles.
        """
        cached = self.__dict__.get("_coarse")
        if cached is None:
            fine = self.clearance
            ny, nx = fine.shape
            b = COARSE_BLOCK
            padded = np.pad(fine, ((0, -ny % b), (0, -nx % b)), mode="edge")
            cached = np.ascontiguousarray(padded.reshape(padded.shape[0] // b, b, -1, b).min(axis=(1, 3)))
            object.__setattr__(self, "_coarse", cached)
        return cached

    @classmethod
    def from_domain(cls, domain: Domain, *, resolution_m: float, clearance_m: float = 0.0) -> "CollisionMap":
        """Build the map; ``clearance_m`` > 0 also blocks free cells closer than that to an obstacle."""
        if domain.bitmap is not None and not domain.polygons and not domain.circles:
            grid, occ = domain.bitmap
            return cls(grid, np.ascontiguousarray(_inflate(occ, grid, clearance_m), dtype=np.uint8))
        grid = GridGeometry.covering(domain.origin_m, domain.size_m, resolution_m)
        ny, nx = grid.shape
        xc, yc = grid.x_centres(), grid.y_centres()
        xe, ye = grid.x_edges(), grid.y_edges()
        occ = np.empty((ny, nx), dtype=bool)
        rows = max(1, 250_000 // (nx + 1))  # rasterise in row blocks to bound memory on big grids
        for r0 in range(0, ny, rows):
            r1 = min(ny, r0 + rows)
            centres = np.stack(np.meshgrid(xc, yc[r0:r1]), axis=-1)
            block = ~domain.is_free(centres)
            # corners: a cell is blocked if any of its four corners is inside an obstacle
            corners = ~domain.is_free(np.stack(np.meshgrid(xe, ye[r0:r1 + 1]), axis=-1))
            block |= corners[:-1, :-1] | corners[1:, :-1] | corners[:-1, 1:] | corners[1:, 1:]
            occ[r0:r1] = block
        if occ.any():
            occ = ndimage.binary_dilation(occ, structure=np.ones((3, 3), bool))
        return cls(grid, np.ascontiguousarray(_inflate(occ, grid, clearance_m), dtype=np.uint8))

    def is_free(self, points_m) -> np.ndarray:
        """True where points (..., 2) fall in unblocked cells of the map."""
        iy, ix, inside = self.grid.to_index(points_m, outside="mask")
        return inside & (self.blocked[iy, ix] == 0)


def _inflate(occ: np.ndarray, grid: GridGeometry, clearance_m: float) -> np.ndarray:
    """Block free cells whose centre is within ``clearance_m`` of an obstacle cell (walls excluded)."""
    if clearance_m <= 0 or not occ.any():
        return occ
    dist = ndimage.distance_transform_edt(~occ, sampling=(grid.cell_m[1], grid.cell_m[0]))
    return occ | (dist < clearance_m)


@dataclass(frozen=True, eq=False)
class World:
    """What stays fixed during a run: the domain, its collision map and the cell-list layout."""

    domain: Domain
    collision: CollisionMap
    cell_m: float
    ncx: int
    ncy: int

    @classmethod
    def build(cls, domain: Domain, swarm: SwarmConfig) -> "World":
        res = swarm.collision_resolution_m or (swarm.sensing_radius_m / 4.0 if swarm.sensing_radius_m > 0 else 0.01)
        cmap = CollisionMap.from_domain(domain, resolution_m=res, clearance_m=swarm.obstacle_clearance_m)
        w, h = domain.size_m
        # about 4 cells a robot; with a counter-based stream, whose results do not depend on the
        # cell list, about 1: fewer cells to clear and count each step, for a few more candidates
        # per neighbour search (with the serial cell list, 1.4-1.5 against 1.6-1.7 ms a step at
        # 100,000 robots on two threads, the motion kernel's time the same; a session script)
        side = 1.0 if swarm.random_stream == "counter" else 0.5
        cell = max(swarm.sensing_radius_m, 1e-3, side * math.sqrt(w * h / max(swarm.robots, 1)))
        return cls(domain, cmap, cell, max(1, int(math.ceil(w / cell))), max(1, int(math.ceil(h / cell))))

    def outer_wall_distance(self) -> np.ndarray | None:
        """Distance, m, from each collision-map cell to the nearest blocked cell joined to the map's
        edge (the outer walls of a floor plan, however thick), or None when no blocked cell touches
        the edge (then the rectangle's sides are the walls)."""
        blocked = np.pad(self.collision.blocked != 0, 1, constant_values=True)
        labels, _ = ndimage.label(blocked, structure=np.ones((3, 3), bool))
        outer = labels == labels[0, 0]
        outer[0, :] = outer[-1, :] = outer[:, 0] = outer[:, -1] = False
        if not outer.any():
            return None
        g = self.collision.grid
        return ndimage.distance_transform_edt(~outer, sampling=(g.cell_m[1], g.cell_m[0]))[1:-1, 1:-1]
