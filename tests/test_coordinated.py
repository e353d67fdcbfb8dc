"""The stronger frontier baselines (swarmmap.explore.coordinated): Burgard's coordination and
explore_lite's cost, on hand-built maps, and the flood against scipy's breadth-first search."""
import numpy as np
import pytest

from swarmmap.explore import ExplorationConfig
from swarmmap.explore.config import CommunicationConfig
from swarmmap.explore.coordinated import CoordinatedFrontier, CostFrontier, coordinated_goal
from swarmmap.explore.frontier import Flood, NearestFrontier, clearance
from swarmmap.explore.lidar import LidarConfig
from swarmmap.explore.occupancy import OccupancyConfig
from swarmmap.grid import GridGeometry


def _Map(p, obs):
    """A thesis-model map on a 0.1 m grid holding P = ``p`` where ``obs``."""
    from swarmmap.explore.occupancy import OccupancyMap

    ny, nx = p.shape
    m = OccupancyMap(GridGeometry((0.0, 0.0), (0.1, 0.1), (ny, nx)), OccupancyConfig(tile_cells=16))
    for ty in range(-(-ny // 16)):
        for tx in range(-(-nx // 16)):
            t, ys, xs = m.tile(ty, tx), slice(ty * 16, (ty + 1) * 16), slice(tx * 16, (tx + 1) * 16)
            h, w = p[ys, xs].shape
            t.values[:h, :w] = np.where(obs[ys, xs], -np.log(p[ys, xs]), 0.0)
            t.observed[:h, :w] = obs[ys, xs]
    return m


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


def _goals(cls, xy, *, broadcast_m=5.0, heading=0.0, **ex):
    grid = GridGeometry((0.0, 0.0), (0.1, 0.1), (30, 60))
    s = cls(np.ones(len(xy)), exploration=ExplorationConfig(robots=len(xy), **ex), occupancy=OccupancyConfig(),
            grid=grid, lidar=LidarConfig(range_max_m=2.5), communication=CommunicationConfig(broadcast_range_m=broadcast_m))
    m, s.heading = _corridor(), np.full(len(xy), heading)  # the headings frontier-cost reads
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


def test_frontier_cost_weighs_the_turn_to_a_frontier_only_where_asked():
    xy, far = [(3.05, 1.55)], dict(frontier_distance_weight=1.0, frontier_size_weight=0.0)  # east is 1 cell nearer
    assert _goals(CostFrontier, xy, heading=np.pi, **far) == [56]  # facing west, the turn unweighted
    assert _goals(CostFrontier, xy, heading=np.pi, frontier_heading_weight=1.0, **far) == [3]  # a half turn costs pi
    assert _goals(CostFrontier, xy, heading=0.0, frontier_heading_weight=1.0, **far) == [56]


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
    flood = Flood(free.shape)
    for _ in range(2):  # the second search reuses the first's arrays
        found, hits = flood(free, np.zeros_like(free), (5, 6), stop=False)
        assert found == -1 and len(hits) == 0
        steps = np.where(flood.seen == flood.gen, flood.steps, -1)
        np.testing.assert_array_equal(np.where(np.isinf(ref), -1, ref).astype(int), steps)
        for c in np.flatnonzero(steps > 0):  # each parent is one step nearer
            assert steps[flood.parent[c]] == steps[c] - 1


def test_clearance_is_the_per_cell_rule():
    """clearance equals its definition asked cell by cell: free, not blocked, and no observed
    non-free or blocked cell within inflate cells (Chebyshev, the window cut by the map)."""
    rng = np.random.default_rng(17)
    for trial in range(20):
        free, observed, _, _ = _random_map(rng)
        blocked = rng.random(free.shape) > 0.97
        inflate = trial % 3
        ny, nx = free.shape
        want = np.zeros_like(free)
        for y in range(ny):
            for x in range(nx):
                win = np.s_[max(y - inflate, 0):y + inflate + 1, max(x - inflate, 0):x + inflate + 1]
                wall = (observed[win] & ~free[win]) | blocked[win]
                want[y, x] = free[y, x] and not blocked[y, x] and not wall.any()
        np.testing.assert_array_equal(clearance(free, observed, blocked, inflate=inflate), want)


def _random_map(rng):
    """Random free, observed and frontier masks of 8-40 cells a side, and a start cell."""
    ny, nx = rng.integers(8, 40, 2)
    free = rng.random((ny, nx)) > rng.uniform(0.05, 0.4)
    observed = free | (rng.random((ny, nx)) > 0.5)
    frontier = free & (rng.random((ny, nx)) > rng.uniform(0.6, 0.98))
    return free, observed, frontier, (int(rng.integers(ny)), int(rng.integers(nx)))


def test_the_coordinated_flood_chooses_as_a_whole_flood_does():
    """The flood that scores goals as it goes and stops where no farther goal can win picks
    coordinated_goal's cell over every goal a whole flood reaches, on random maps."""
    rng = np.random.default_rng(11)
    for trial in range(60):
        free, observed, frontier, start = _random_map(rng)
        ny, nx = free.shape
        others = rng.uniform(0, max(ny, nx), (int(rng.integers(0, 4)), 2)).round()
        beta, radius = float(rng.choice([0.0, 0.5, 1.0, 3.0])), float(rng.uniform(3, 20))
        flood, drive = Flood((ny, nx)), clearance(free, observed, inflate=int(trial % 2))
        _, flat = flood(drive, frontier, start, stop=False)
        if not len(flat):
            continue
        cells = np.column_stack([flat // nx, flat % nx])
        want = flat[coordinated_goal(cells, flood.steps[flat] * 0.1, others, radius_cells=radius, beta=beta,
                                     range_m=2.0)]
        got, _ = flood(drive, frontier, start, stop=False,
                       score=dict(others=others, radius=radius, beta=beta, step_m=0.1, range_m=2.0))
        assert got == want


@pytest.mark.parametrize("model", ["thesis", "log-odds"])
def test_incremental_frontier_masks_equal_a_whole_map_recomputation(model):
    """FrontierMasks synced after every scan and exchange (tiles of 16 cells, edge tiles cut by the
    grid, some syncs of a few tiles only) hold the observed, free and frontier cells that
    frontier_cells computes from the whole map, and the clear cells clearance does."""
    from swarmmap import domains as dm
    from swarmmap.explore.consensus import exchange
    from swarmmap.explore.frontier import FrontierMasks, frontier_cells
    from swarmmap.explore.occupancy import OccupancyMap, update

    rng = np.random.default_rng(5)
    d = dm.from_shapes((5.3, 4.1), obstacles=[[(1.0, 1.0), (2.0, 1.0), (2.0, 1.6), (1.0, 1.6)]])
    cfg = OccupancyConfig(model=model, resolution_m=0.1, tile_cells=16)
    maps = [OccupancyMap.over(d, cfg) for _ in range(2)]
    masks = [FrontierMasks(maps[0].grid.shape, free_below=cfg.free_below) for _ in range(2)]
    angles = np.linspace(-np.pi, np.pi, 24, endpoint=False)
    for step in range(40):
        k = step % 2
        update(maps[k], (*rng.uniform(0.2, [5.1, 3.9]), rng.uniform(-np.pi, np.pi)), angles,
               rng.uniform(0.3, 1.5, 24), range_max=1.2, sigma=0.01)
        if step % 7 == 6:
            exchange(*maps)
        for m, mk in zip(maps, masks):
            if step % 5 == 4:  # a few tiles first, then the rest
                mk.sync(m, list(m.tiles)[:2])
            mk.sync(m)
            p, obs = m.occupancy()
            np.testing.assert_array_equal(mk.observed, obs)
            np.testing.assert_array_equal(mk.free, obs & (p < cfg.free_below))
            np.testing.assert_array_equal(mk.frontier, frontier_cells(p, obs, free_below=cfg.free_below))
            np.testing.assert_array_equal(mk.clear, clearance(obs & (p < cfg.free_below), obs, inflate=1))


def test_frontier_groups_are_scipys_labels():
    from scipy import ndimage

    from swarmmap.explore.coordinated import _frontier_groups

    rng = np.random.default_rng(3)
    for trial in range(30):
        ny, nx = rng.integers(5, 30, 2)
        frontier = rng.random((ny, nx)) > rng.uniform(0.4, 0.9)
        labels, want_n = ndimage.label(frontier, structure=np.ones((3, 3), bool))
        cells = np.flatnonzero(frontier)
        mark, label, queue = np.zeros(ny * nx, np.int32), np.zeros(ny * nx, np.int32), np.empty(ny * nx, np.int64)
        size, sum_y, sum_x = (np.empty(ny * nx, np.int64) for _ in range(3))
        for gen in (1, 2):  # a second call over the same arrays
            n = _frontier_groups(frontier, cells, mark, label, gen, queue, size, sum_y, sum_x)
            assert n == want_n
            np.testing.assert_array_equal(label[cells], labels.ravel()[cells] - 1)  # scipy's numbering
            yy, xx = np.divmod(cells, nx)
            np.testing.assert_array_equal(size[:n], np.bincount(label[cells], minlength=n))
            np.testing.assert_array_equal(sum_y[:n], np.bincount(label[cells], yy, n))
            np.testing.assert_array_equal(sum_x[:n], np.bincount(label[cells], xx, n))


def test_the_group_scored_flood_chooses_as_a_whole_flood_does():
    """Scoring a gain per frontier group at the first cell of it the search reaches, and stopping
    once no farther group can win, picks the group a whole flood's nearest cells per group pick
    (largest gain - w V, the first group in raster order among equals), at that group's distance."""
    from scipy import ndimage

    rng = np.random.default_rng(13)
    for trial in range(60):
        free, observed, frontier, start = _random_map(rng)
        ny, nx = free.shape
        labels, n = ndimage.label(frontier, structure=np.ones((3, 3), bool))
        if not n:
            continue
        gain, w = rng.choice([0.0, 0.5, 1.0, 2.0], n), float(rng.choice([0.0, 0.3, 1.0]))
        flood, drive = Flood((ny, nx)), clearance(free, observed, inflate=1)
        _, flat = flood(drive, frontier, start, stop=False)
        if not len(flat):
            continue
        steps, group = flood.steps[flat], labels.ravel()[flat] - 1
        near = {g: steps[group == g].min() for g in np.unique(group)}
        value = {g: gain[g] - w * (near[g] * 0.1) / 1.0 for g in near}
        best = max(near, key=lambda g: (value[g], -g))
        got, _ = flood(drive, frontier, start, stop=False, score=dict(
            beta=w, step_m=0.1, range_m=1.0, label=(labels.ravel() - 1).astype(np.int32), gain=gain,
            key=np.arange(n)))
        assert labels.ravel()[got] - 1 == best and flood.steps[got] == near[best]
