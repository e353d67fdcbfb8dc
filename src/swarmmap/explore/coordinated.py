"""Stronger frontier baselines than the nearest frontier (:mod:`swarmmap.explore.frontier`):

* ``frontier-coordinated`` (Burgard, Moors, Stachniss and Schneider, "Coordinated multi-robot
  exploration", IEEE T-RO 21(3), 2005): a robot that plans picks the frontier cell f of largest
  U(f) - beta V(f), V the path length over its known-free cells in lidar ranges and U its utility,
  1 less P(|f - t_j|) = max(0, 1 - |f - t_j| / r) for the goal t_j of every robot j within
  broadcast range (r the lidar range): frontiers that another robot is already heading near are
  worth less. A robot knows only the goals of the robots in range, so the coordination fades as
  the communication does; with none in range it drives to the nearest frontier.
* ``frontier-cost`` (explore_lite's ``frontierCost``): frontier cells grouped into 8-connected
  frontiers; a robot drives to the frontier of least w_d d - w_s s + w_h |dtheta|, d the path
  length to its nearest cell (m), s the frontier's length (m, cells times the cell size) and dtheta
  the turn from the robot's heading, to the frontier cell nearest the frontier's centroid.
  explore_lite's defaults (potential_scale 3, gain_scale 1, orientation_scale 0, all multiplied by
  the cell size) at 0.1 m cells are w_d = 0.3 per m, w_s = 1 and w_h = 0.

Both flood the whole reachable known-free area from the robot once per plan
(:func:`~swarmmap.explore.frontier.search`, the search of the nearest frontier without its stop).
"""
from __future__ import annotations

import numpy as np

from .frontier import NearestFrontier, path_to, search


def coordinated_goal(cells_yx: np.ndarray, path_m: np.ndarray, others_yx: np.ndarray, *, radius_cells: float,
                     beta: float, range_m: float) -> int:
    """The index into the frontier cells ``cells_yx`` (k, 2) of Burgard's choice: largest U - beta V
    with V = ``path_m`` (k,) / ``range_m`` and U = 1 - sum_j max(0, 1 - |f - t_j| / radius) over the
    other robots' goal cells ``others_yx`` (j, 2), distances in cells."""
    utility = np.ones(len(cells_yx))
    for t in others_yx:
        d = np.hypot(*(cells_yx - t).T)
        utility -= np.clip(1.0 - d / radius_cells, 0.0, None)
    return int(np.argmax(utility - beta * path_m / range_m))


class _FloodFrontier(NearestFrontier):
    """The nearest-frontier robot's bumps, blacklist and re-planning, with a goal chosen among every
    reachable frontier cell by :meth:`choose`."""

    def _route(self, i, p, obs, start, *, inflate):
        parent, steps, _, goals, frontier = search(p, obs, start, free_below=self.free_below, exclude=self.black[i],
                                                   blocked=self.bumped[i], inflate=inflate, stop=False)
        flat = np.flatnonzero(goals.ravel() & (steps >= 0))  # the goal cells the flood reached
        if not len(flat):
            return np.zeros((0, 2), np.int64)
        nx = p.shape[1]
        cells = np.column_stack([flat // nx, flat % nx])
        k = self.choose(i, cells, flat, steps[flat] * min(self.grid.cell_m), frontier, start)
        return path_to(parent, int(flat[k]), nx)

    def choose(self, i, cells, flat, path_m, frontier, start) -> int:
        """Robot i's goal: an index into the reachable goal cells ``cells`` (k, 2) (flat indices
        ``flat``, path lengths ``path_m`` m), given every frontier cell of its map (ny, nx)."""
        raise NotImplementedError


class CoordinatedFrontier(_FloodFrontier):
    """``frontier-coordinated`` (see the module docstring): Burgard's choice of goal."""

    def __init__(self, first_steps, *, exploration, occupancy, grid, lidar, communication, **kw):
        super().__init__(first_steps, exploration=exploration, occupancy=occupancy, grid=grid, **kw)
        self.beta, self.range_m = exploration.frontier_beta, lidar.range_max_m
        self.radius_cells = lidar.range_max_m / min(grid.cell_m)
        self.broadcast_m = communication.broadcast_range_m

    def choose(self, i, cells, flat, path_m, frontier, start) -> int:
        near = np.hypot(*(self.xy - self.xy[i]).T) <= self.broadcast_m
        others = np.array([self.goals[j] for j in np.flatnonzero(near) if j != i and self.goals[j] is not None],
                          float).reshape(-1, 2)
        return coordinated_goal(cells, path_m, others, radius_cells=self.radius_cells, beta=self.beta,
                                range_m=self.range_m)


class CostFrontier(_FloodFrontier):
    """``frontier-cost`` (see the module docstring): explore_lite's frontier cost."""

    def __init__(self, first_steps, *, exploration, occupancy, grid, **kw):
        super().__init__(first_steps, exploration=exploration, occupancy=occupancy, grid=grid, **kw)
        self.weights = (exploration.frontier_distance_weight, exploration.frontier_size_weight,
                        exploration.frontier_heading_weight)
        self.heading = np.zeros(self.n)

    def steer(self, k, maps, xy, heading, step):
        self.heading = heading
        return super().steer(k, maps, xy, heading, step)

    def choose(self, i, cells, flat, path_m, frontier, start) -> int:
        from scipy import ndimage

        labels, _ = ndimage.label(frontier, structure=np.ones((3, 3), bool))
        length_m = np.bincount(labels.ravel()) * min(self.grid.cell_m)  # each frontier's, reached or not
        lab = labels.ravel()[flat]  # the frontier each reached cell belongs to
        order = np.argsort(lab, kind="stable")
        ids, starts = np.unique(lab[order], return_index=True)
        cells = cells.astype(float)
        w_d, w_s, w_h = self.weights
        best, goal = np.inf, -1
        for g, members in zip(ids, np.split(order, starts[1:])):
            centre = cells[members].mean(axis=0)
            to = centre - np.array(start, float)
            turn = abs(np.angle(np.exp(1j * (np.arctan2(to[0], to[1]) - self.heading[i]))))
            cost = w_d * path_m[members].min() - w_s * length_m[g] + w_h * turn
            if cost < best:
                best, goal = cost, int(members[np.argmin(np.hypot(*(cells[members] - centre).T))])
        return goal
