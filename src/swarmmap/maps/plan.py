"""Routes a robot can drive: planning on the AGVD roadmap with a clearance (thesis section 5.4.3 and beyond).

A generalized Voronoi diagram exists to keep robots away from obstacles; :class:`RoutePlanner`
keeps that promise for a requested clearance C. It plans on the AGVD cells (Algorithm 3) as a
graph (8-connected cells, edge lengths in metres), keeping only the cells whose clearance (the
distance to the nearest estimated obstacle or outer wall) is at least C. The start and the goal
join it by straight connectors whose every point keeps C; a straight segment from start to goal
that keeps C is a route of its own. ``mode = "shortest"`` takes the shortest such route;
``"safest"`` first finds the largest clearance any route keeps (a bottleneck path, by bisection
over the cells' clearances) and then the shortest route that keeps it. Either route is then
shortened by shortcuts between its points, each taken only where the whole segment keeps the
route's clearance, so smoothing never lowers it. The graph is built once per map
(:meth:`RoutePlanner.build`); a query is a Dijkstra search on it (``scipy.sparse.csgraph``).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph
from scipy.spatial import cKDTree

from ..errors import ParameterError, SwarmmapError
from ..grid import GridGeometry

PlanMode = Literal["shortest", "safest"]


@dataclass(frozen=True, eq=False)
class Route:
    """A planned route: ``points`` (k, 2) m from start to goal, its length (m), the smallest clearance
    along it on the estimated map (m), the clearance asked for (m) and the mode."""

    points: np.ndarray
    length_m: float
    min_clearance_m: float
    clearance_requested_m: float
    mode: str

    def corridor(self, grid: GridGeometry) -> np.ndarray:
        """The cells (ny, nx) bool within the requested clearance of the route: the space it keeps free."""
        from scipy import ndimage

        dense = np.concatenate([a + np.linspace(0.0, 1.0, 50)[:, None] * (b - a)
                                for a, b in zip(self.points[:-1], self.points[1:])])
        iy, ix = grid.to_index(dense)
        on = np.zeros(grid.shape, bool)
        on[iy, ix] = True
        return ndimage.distance_transform_edt(~on, sampling=(grid.cell_m[1], grid.cell_m[0])) <= \
            max(self.clearance_requested_m, 0.5 * min(grid.cell_m))

    def geojson(self) -> dict:
        """A GeoJSON Feature with the route as a LineString in metres (a local, non-geographic frame)."""
        return {"type": "Feature",
                "properties": {"length_m": self.length_m, "min_clearance_m": self.min_clearance_m,
                               "clearance_requested_m": self.clearance_requested_m, "mode": self.mode, "units": "m"},
                "geometry": {"type": "LineString", "coordinates": np.round(self.points, 6).tolist()}}


@dataclass(frozen=True, eq=False)
class RoutePlanner:
    """The AGVD cells of one map as a graph, with the map's clearance field; build with :meth:`build`."""

    grid: GridGeometry
    clearance_m: np.ndarray
    cells: np.ndarray
    cell_xy: np.ndarray
    cell_clearance: np.ndarray
    graph: sp.csr_matrix
    tree: cKDTree

    @classmethod
    def build(cls, clearance_m: np.ndarray, agvd_cells: np.ndarray, grid: GridGeometry) -> "RoutePlanner":
        """The planner of a map: ``clearance_m`` (ny, nx), m, from each free cell's centre to the nearest
        obstacle or outer wall (0 on obstacles), and the AGVD cells (ny, nx) bool."""
        clearance_m = np.asarray(clearance_m, float)
        cells = np.argwhere(np.asarray(agvd_cells, bool))
        index = -np.ones(grid.shape, np.int64)
        index[cells[:, 0], cells[:, 1]] = np.arange(len(cells))
        rows, cols, lengths = [], [], []
        dx, dy = grid.cell_m
        for oy, ox in ((0, 1), (1, 0), (1, 1), (1, -1)):
            ny, nx = cells[:, 0] + oy, cells[:, 1] + ox
            ok = (ny >= 0) & (ny < grid.shape[0]) & (nx >= 0) & (nx < grid.shape[1])
            j = np.full(len(cells), -1)
            j[ok] = index[ny[ok], nx[ok]]
            has = j >= 0
            rows.append(np.flatnonzero(has))
            cols.append(j[has])
            lengths.append(np.full(int(has.sum()), float(np.hypot(ox * dx, oy * dy))))
        r, c, w = (np.concatenate(a) for a in (rows, cols, lengths))
        n = len(cells)
        graph = sp.coo_matrix((np.concatenate([w, w]), (np.concatenate([r, c]), np.concatenate([c, r]))),
                              shape=(n, n)).tocsr()
        xy = grid.to_world(cells[:, 0], cells[:, 1]).reshape(-1, 2)
        return cls(grid=grid, clearance_m=clearance_m, cells=cells, cell_xy=xy,
                   cell_clearance=clearance_m[cells[:, 0], cells[:, 1]], graph=graph, tree=cKDTree(xy))

    # -- clearance along segments --------------------------------------------------------------

    @property
    def margin_m(self) -> float:
        """Half a cell's diagonal: a point's clearance is at least its cell centre's minus this."""
        return 0.5 * float(np.hypot(*self.grid.cell_m))

    def clearance_at(self, points_m) -> np.ndarray:
        """A lower bound of the clearance (m) at points (..., 2): their cells' clearance less
        :attr:`margin_m` (at least 0 in a free cell); -1 outside the grid or in an obstacle."""
        iy, ix, inside = self.grid.to_index(np.asarray(points_m, float), outside="mask")
        c = np.where(inside, self.clearance_m[iy, ix], 0.0)
        return np.where(c > 0, np.maximum(c - self.margin_m, 0.0), -1.0)

    def segment_clearance(self, a, b) -> float:
        """A lower bound of the smallest clearance (m) along the straight segment a-b, sampled every
        quarter cell."""
        a, b = np.asarray(a, float), np.asarray(b, float)
        n = int(np.ceil(np.linalg.norm(b - a) / (0.25 * min(self.grid.cell_m)))) + 2
        return float(self.clearance_at(a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)).min())

    # -- queries -------------------------------------------------------------------------------

    def _connectors(self, p, keep: float, candidates: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """AGVD cells reachable from ``p`` by a straight segment keeping ``keep``: (indices, lengths m,
        the segments' clearances m)."""
        usable = self.cell_clearance - self.margin_m >= keep
        if not usable.any():
            return np.zeros(0, np.int64), np.zeros(0), np.zeros(0)
        _, near = self.tree.query(p, k=min(len(self.cells), 8 * candidates))
        near = np.atleast_1d(near)
        near = near[usable[near]][:candidates]
        clear = np.array([self.segment_clearance(p, self.cell_xy[j]) for j in near])
        good = clear >= keep
        return near[good], np.linalg.norm(self.cell_xy[near[good]] - p, axis=1), clear[good]

    def _search(self, start, goal, keep: float, candidates: int):
        """The shortest route keeping ``keep`` as (points, length) or None."""
        if self.segment_clearance(start, goal) >= keep:
            return np.array([start, goal], float), float(np.linalg.norm(goal - start))
        si, sl, _ = self._connectors(start, keep, candidates)
        gi, gl, _ = self._connectors(goal, keep, candidates)
        if si.size == 0 or gi.size == 0:
            return None
        usable = self.cell_clearance - self.margin_m >= keep
        g = self.graph.tocoo()
        m = usable[g.row] & usable[g.col]
        n = len(self.cells)
        rows = np.concatenate([g.row[m], np.full(si.size, n), gi])
        cols = np.concatenate([g.col[m], si, np.full(gi.size, n + 1)])
        vals = np.concatenate([g.data[m], sl, gl])
        graph = sp.coo_matrix((vals, (rows, cols)), shape=(n + 2, n + 2)).tocsr()
        dist, pred = csgraph.dijkstra(graph, directed=True, indices=n, return_predecessors=True)
        if not np.isfinite(dist[n + 1]):
            return None
        path, j = [], pred[n + 1]
        while j != n:
            path.append(j)
            j = pred[j]
        pts = np.vstack([start, self.cell_xy[path[::-1]], goal])
        return pts, float(dist[n + 1])

    def _shortcut(self, pts: np.ndarray, keep: float) -> np.ndarray:
        """Greedy string pulling: from each point jump to a far later point whose segment keeps ``keep``,
        found by galloping (steps doubled while the segment keeps it, then bisection), so a path of k
        points costs O(k log k) segment checks; every segment taken is checked."""
        out, i, last = [pts[0]], 0, len(pts) - 1
        while i < last:
            if self.segment_clearance(pts[i], pts[last]) >= keep:
                out.append(pts[last])
                break
            good, step = i + 1, 1
            while good + step <= last and self.segment_clearance(pts[i], pts[good + step]) >= keep:
                good += step
                step *= 2
            bad = min(good + step, last)
            while bad - good > 1:
                mid = (good + bad) // 2
                if self.segment_clearance(pts[i], pts[mid]) >= keep:
                    good = mid
                else:
                    bad = mid
            out.append(pts[good])
            i = good
        return np.array(out)

    def best_clearance(self, start, goal, *, candidates: int = 30) -> float:
        """The largest clearance (m) that some route from start to goal keeps: the straight segment's,
        or the bottleneck of the best roadmap route (by bisection over the cells' clearances); 0 if no
        route joins them."""
        start, goal = np.asarray(start, float), np.asarray(goal, float)
        cap = float(min(self.clearance_at(start), self.clearance_at(goal)))
        levels = np.unique(np.concatenate([[0.0], self.cell_clearance - self.margin_m]))
        levels = levels[(levels >= 0) & (levels <= cap)]
        if self._search(start, goal, 0.0, candidates) is None:
            return 0.0
        lo, hi = 0, len(levels)  # a route keeps levels[lo]; none keeps levels[hi] (or hi is past the end)
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if self._search(start, goal, float(levels[mid]), candidates) is not None:
                lo = mid
            else:
                hi = mid
        return max(float(levels[lo]), self.segment_clearance(start, goal))

    def plan(self, start, goal, *, clearance_m: float = 0.0, mode: PlanMode = "shortest",
             candidates: int = 30) -> Route:
        """The route from ``start`` to ``goal`` (m) that keeps ``clearance_m`` from every estimated
        obstacle and outer wall, by ``mode``.

        Raises :class:`~swarmmap.errors.ParameterError` naming ``start`` or ``goal`` when it lies off
        the map, in an obstacle or nearer than ``clearance_m`` to one, naming ``clearance_m`` when it
        is negative or no route keeps it (with the largest clearance any route keeps), and naming
        ``mode`` when it is neither mode.

        Examples
        --------
        The shortest route across a 2 m domain with two obstacles that keeps 0.1 m from both:

        >>> import numpy as np
        >>> from scipy import ndimage
        >>> from swarmmap import GridGeometry
        >>> from swarmmap.maps.plan import RoutePlanner
        >>> from swarmmap.maps.roadmap import agvd
        >>> from swarmmap.maps.segment import segment_obstacles
        >>> grid = GridGeometry.covering((0.0, 0.0), (2.0, 2.0), 0.04)
        >>> p = np.ones(grid.shape)
        >>> p[10:20, 10:20] = p[30:40, 28:42] = 0.0
        >>> p = ndimage.gaussian_filter(p, 1.5)
        >>> a = agvd(p >= 0.5, segment_obstacles(p, 0.5).labels, grid)
        >>> route = RoutePlanner.build(a.clearance_m, a.cells, grid).plan((0.2, 0.2), (1.8, 1.8), clearance_m=0.1)
        >>> round(route.length_m, 2), route.min_clearance_m >= 0.1
        (2.65, True)
        """
        if not np.isfinite(clearance_m) or clearance_m < 0:
            raise ParameterError("clearance_m", clearance_m, "a clearance >= 0 in metres")
        if mode not in ("shortest", "safest"):
            raise ParameterError("mode", mode, "'shortest' or 'safest'")
        start, goal = np.asarray(start, float), np.asarray(goal, float)
        for name, p in (("start", start), ("goal", goal)):
            iy, ix, inside = self.grid.to_index(p, outside="mask")
            if not inside:
                xmin, xmax, ymin, ymax = self.grid.bounds_m
                raise ParameterError(name, p.tolist(),
                                     f"a point of the map [{xmin:g}, {xmax:g}] x [{ymin:g}, {ymax:g}] m")
            c = float(self.clearance_at(p))
            if c < 0:
                raise ParameterError(name, p.tolist(), "a free point of the map (it is in an estimated obstacle)")
            if c < clearance_m:
                raise ParameterError(name, p.tolist(), f"a point at least the clearance {clearance_m:g} m from "
                                     f"every obstacle and wall (it is {c:.3f} m away)")
        if np.allclose(start, goal, rtol=0.0, atol=1e-9):
            raise ParameterError("goal", goal.tolist(), "a point other than the start")
        keep = clearance_m
        if mode == "safest":
            keep = max(clearance_m, self.best_clearance(start, goal, candidates=candidates))
        found = self._search(start, goal, keep, candidates)
        if found is None:
            best = self.best_clearance(start, goal, candidates=candidates)
            if best <= 0 and self._search(start, goal, 0.0, candidates) is None:
                raise SwarmmapError("no route: start and goal are on disconnected parts of the roadmap")
            raise ParameterError("clearance_m", clearance_m, f"at most {best:.3f} m, the largest clearance any "
                                 "route between start and goal keeps")
        pts = self._shortcut(found[0], keep)
        keep_pts = np.concatenate([[True], np.any(np.diff(pts, axis=0) != 0, axis=1)])
        pts = pts[keep_pts]
        clear = min(self.segment_clearance(a, b) for a, b in zip(pts[:-1], pts[1:]))
        return Route(points=pts, length_m=float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1))),
                     min_clearance_m=clear, clearance_requested_m=float(clearance_m), mode=mode)
