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
  length to its nearest reachable cell (m), s the frontier's length (m, cells times the cell size)
  and dtheta the turn from the robot's heading to the centroid of all its cells (explore_lite's
  centroid), and its goal is that nearest cell. explore_lite's defaults (potential_scale 3,
  gain_scale 1, orientation_scale 0, all multiplied by the cell size) at 0.1 m cells are
  w_d = 0.3 per m, w_s = 1 and w_h = 0 (the goal: ``docs/chapter7.md``).

Both score frontiers inside the search of the nearest frontier
(:class:`~swarmmap.explore.frontier.Flood`) as it reaches them and stop once no farther frontier
can win, with the choice of a whole flood.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .frontier import NearestFrontier


def coordinated_goal(cells_yx: np.ndarray, path_m: np.ndarray, others_yx: np.ndarray, *, radius_cells: float,
                     beta: float, range_m: float) -> int:
    """The index into the frontier cells ``cells_yx`` (k, 2) of Burgard's choice: largest U - beta V
    with V = ``path_m`` (k,) / ``range_m`` and U = 1 - sum_j max(0, 1 - |f - t_j| / radius) over the
    other robots' goal cells ``others_yx`` (j, 2), distances in cells. Over every goal a whole
    flood reaches, this is the reference the scored search of :class:`CoordinatedFrontier` is tested
    against."""
    utility = np.ones(len(cells_yx))
    for t in others_yx:
        d = np.hypot(*(cells_yx - t).T)
        utility -= np.clip(1.0 - d / radius_cells, 0.0, None)
    return int(np.argmax(utility - beta * path_m / range_m))


class CoordinatedFrontier(NearestFrontier):
    """``frontier-coordinated`` (see the module docstring): Burgard's choice of goal."""

    def __init__(self, first_steps, *, exploration, occupancy, grid, lidar, communication, **kw):
        super().__init__(first_steps, exploration=exploration, occupancy=occupancy, grid=grid, **kw)
        self.beta, self.range_m = exploration.frontier_beta, lidar.range_max_m
        self.radius_cells = lidar.range_max_m / min(grid.cell_m)
        self.broadcast_m = communication.broadcast_range_m

    def _route(self, i, start, *, inflate):
        """The flood scores the goals itself and ends where no farther goal can win
        (:class:`~swarmmap.explore.frontier.Flood`'s ``score``), with :func:`coordinated_goal`'s choice."""
        near = np.hypot(*(self.xy - self.xy[i]).T) <= self.broadcast_m
        others = np.array([self.goals[j] for j in np.flatnonzero(near) if j != i and self.goals[j] is not None],
                          float).reshape(-1, 2)
        goal, _ = self._search(i, start, inflate=inflate, stop=False, score=dict(
            others=others, radius=self.radius_cells, beta=self.beta, step_m=min(self.grid.cell_m), range_m=self.range_m))
        return self.flood.path_to(goal) if goal >= 0 else np.zeros((0, 2), np.int64)


@njit(cache=True)
def _frontier_groups(frontier, cells, mark, label, gen, queue, size, sum_y, sum_x):
    """The 8-connected groups of ``frontier`` (ny, nx) bool as scipy.ndimage.label numbers them
    (in raster order of their first cells), its ``cells`` (flat indices, increasing) given: each
    frontier cell's group in ``label`` (ny * nx, valid where ``mark`` holds ``gen``), per group its
    cells (``size``) and the sums of their rows and columns (``sum_y``, ``sum_x``: integers, so the
    centroid is exact). Returns the number of groups. Written here so that the grouping, the counts
    and the centroids cost one pass over the frontier, not scipy's labelling of the map plus a
    bincount per plan."""
    ny, nx = frontier.shape
    groups = 0
    for s in cells:
        if mark[s] != gen:
            mark[s], label[s], queue[0] = gen, groups, s
            head, tail, sy, sx = 0, 1, 0, 0
            while head < tail:
                c = queue[head]
                head += 1
                cy, cx = c // nx, c % nx
                sy += cy
                sx += cx
                for y in range(max(cy - 1, 0), min(cy + 2, ny)):
                    for x in range(max(cx - 1, 0), min(cx + 2, nx)):
                        if frontier[y, x] and mark[y * nx + x] != gen:
                            mark[y * nx + x], label[y * nx + x], queue[tail] = gen, groups, y * nx + x
                            tail += 1
            size[groups], sum_y[groups], sum_x[groups] = tail, sy, sx
            groups += 1
    return groups


class CostFrontier(NearestFrontier):
    """``frontier-cost`` (see the module docstring): explore_lite's frontier cost."""

    def __init__(self, first_steps, *, exploration, occupancy, grid, **kw):
        super().__init__(first_steps, exploration=exploration, occupancy=occupancy, grid=grid, **kw)
        self.weights = (exploration.frontier_distance_weight, exploration.frontier_size_weight,
                        exploration.frontier_heading_weight)
        self.heading = np.zeros(self.n)
        size = grid.shape[0] * grid.shape[1]
        self.mark, self.label, self.queue = np.zeros(size, np.int32), np.zeros(size, np.int32), np.empty(size, np.int64)
        self.size, self.sum_y, self.sum_x = (np.empty(size, np.int64) for _ in range(3))
        self.gen = 0

    def steer(self, k, maps, xy, heading, step):
        self.heading = heading
        return super().steer(k, maps, xy, heading, step)

    def _route(self, i, start, *, inflate):
        """Every frontier of the map grouped (8-connected), each group's gain w_s s - w_h |turn|
        (s its length, the turn to the centroid of all its cells), then the search scores each
        group at the first of its cells it reaches, d that cell's path length, and ends where no
        farther group can win (:class:`~swarmmap.explore.frontier.Flood`'s ``score``)."""
        self.gen += 1
        frontier = self.masks[i].frontier
        n = _frontier_groups(frontier, np.flatnonzero(frontier), self.mark, self.label, self.gen, self.queue,
                             self.size, self.sum_y, self.sum_x)
        if not n:
            return np.zeros((0, 2), np.int64)
        (w_d, w_s, w_h), size, cell = self.weights, self.size[:n], min(self.grid.cell_m)
        gain = w_s * size * cell
        if w_h:  # the turn to each group's centroid, worked out only where it is weighted
            dy, dx = self.sum_y[:n] / size - start[0], self.sum_x[:n] / size - start[1]
            gain = gain - w_h * np.abs(np.angle(np.exp(1j * (np.arctan2(dy, dx) - self.heading[i]))))
        goal, _ = self._search(i, start, inflate=inflate, stop=False, score=dict(  # ties: the group first in raster order
            beta=w_d, step_m=cell, range_m=1.0, label=self.label, gain=gain, key=np.arange(n)))
        return self.flood.path_to(goal) if goal >= 0 else np.zeros((0, 2), np.int64)
