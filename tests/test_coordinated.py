"""The stronger frontier baselines (swarmmap.explore.coordinated): Burgard's coordination and
explore_lite's cost, on hand-built maps, and the flood against scipy's breadth-first search."""
import numpy as np

from swarmmap.explore import ExplorationConfig
from swarmmap.explore.config import CommunicationConfig
from swarmmap.explore.coordinated import CoordinatedFrontier, CostFrontier
from swarmmap.explore.frontier import NearestFrontier, flood
from swarmmap.explore.lidar import LidarConfig
from swarmmap.explore.occupancy import OccupancyConfig
from swarmmap.grid import GridGeometry


class _Map:
    def __init__(self, p, obs):
        self.p, self.obs = p, obs

    def occupancy(self):
        return self.p, self.obs


def _corridor(left_door=3):
    """A known corridor (rows 10-20, columns 3-56) walled round, open to the unknown through a
    doorway of ``left_door`` cells at its west end and one of 11 cells at its east end."""
    obs = np.zeros((30, 60), bool)
    obs[9:22, 2:58] = True
    p = np.where(obs, 0.05, 0.5)
    p[9, 2:58] = p[21, 2:58] = 1.0  # north and south walls
    p[9:22, 2] = 1.0
    obs[14:14 + left_door, 2] = False  # the west doorway: unknown cells
    obs[10:21, 57] = False  # the east end, all unknown
    return _Map(p, obs)


def _goals(cls, xy, *, broadcast_m=5.0, **ex):
    grid = GridGeometry((0.0, 0.0), (0.1, 0.1), (30, 60))
    s = cls(np.ones(len(xy)), exploration=ExplorationConfig(robots=len(xy), **ex), occupancy=OccupancyConfig(),
            grid=grid, lidar=LidarConfig(range_max_m=2.5), communication=CommunicationConfig(broadcast_range_m=broadcast_m))
    m = _corridor()
    s.replan(0, [m] * len(xy), np.asarray(xy, float))
    return [g[1] for g in s.goals]  # the goals' columns


def test_coordinated_robots_split_where_nearest_frontier_robots_share_a_goal():
    xy = [(2.05, 1.55), (2.15, 1.55)]  # cells (15, 20) and (15, 21): the west doorway is nearer to both
    assert _goals(NearestFrontier, xy) == [3, 3]
    assert _goals(CoordinatedFrontier, xy) == [3, 56]  # the second knows the first's goal: it goes east
    # out of broadcast range robots know no goal but their own: both go west, as the nearest frontier
    assert _goals(CoordinatedFrontier, xy, broadcast_m=0.05) == [3, 3]


def test_frontier_cost_prefers_a_long_frontier_a_little_farther():
    xy = [(3.05, 1.55)]  # column 30: the west doorway (3 cells) 27 cells off, the east end (11) 26 off
    assert _goals(CostFrontier, [(2.05, 1.55)]) == [56]  # the west door is 18 cells off, the east 35
    assert _goals(CostFrontier, [(2.05, 1.55)], frontier_size_weight=0.0) == [3]  # on distance alone
    assert _goals(CostFrontier, xy, frontier_distance_weight=1.0, frontier_size_weight=0.0) == [56]


def test_the_flood_equals_scipys_breadth_first_search():
    from scipy.sparse import csgraph, lil_matrix

    rng = np.random.default_rng(7)
    free = rng.random((14, 17)) > 0.3
    free[5, 6] = True
    ny, nx = free.shape
    g = lil_matrix((ny * nx, ny * nx))
    for y in range(ny):
        for x in range(nx):
            for dy in (-1, 0, 1):
                for dx in (-1, 0, 1):
                    yy, xx = y + dy, x + dx
                    if (dy or dx) and 0 <= yy < ny and 0 <= xx < nx and free[y, x] and free[yy, xx] and (
                            not (dy and dx) or (free[y, xx] and free[yy, x])):
                        g[y * nx + x, yy * nx + xx] = 1
    ref = csgraph.shortest_path(g.tocsr(), unweighted=True, indices=5 * nx + 6)
    parent, steps, found = flood(free, np.zeros_like(free), 0, np.zeros_like(free), 5, 6, False)
    assert found == -1
    np.testing.assert_array_equal(np.where(np.isinf(ref), -1, ref).astype(int), steps)
    for c in np.flatnonzero(steps > 0):  # each parent is one step nearer
        assert steps[parent[c]] == steps[c] - 1
