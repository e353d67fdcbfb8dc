"""Occupancy maps: the inverse models' closed forms on a single beam, tile-tracked consensus."""
import math

import numpy as np
import pytest

from swarmmap import domains as dm
from swarmmap.grid import GridGeometry
from swarmmap.explore.consensus import exchange, random_matching
from swarmmap.explore.occupancy import (OccupancyConfig, OccupancyMap, beam_cells, thesis_l, update,
                                        update_scans)
from swarmmap.explore.tilestats import SwarmStats
from swarmmap.explore.tiles import TilePool


def test_beam_cells_match_dense_sampling(rng):
    for _ in range(50):
        x, y = rng.uniform(0.3, 1.7, 2)
        a = rng.uniform(-np.pi, np.pi)
        ux, uy = math.cos(a), math.sin(a)
        out = np.empty(200, np.int64), np.empty(200, np.int64), np.empty(200)
        k = beam_cells(0.0, 0.0, 0.05, 0.05, x, y, ux, uy, 0.8, *out)
        t = np.linspace(0.0, 0.8, 20001)
        cells = np.floor(np.column_stack([y + t * uy, x + t * ux]) / 0.05).astype(int)
        order = [tuple(c) for i, c in enumerate(cells) if i == 0 or tuple(c) != tuple(cells[i - 1])]
        got = list(zip(out[0][:k].tolist(), out[1][:k].tolist()))
        assert got[: len(order)] == order and len(got) - len(order) <= 1  # at most the cell where it ends
        centres = (np.array(got) + 0.5) * 0.05
        np.testing.assert_allclose(out[2][:k], np.hypot(centres[:, 1] - x, centres[:, 0] - y))


def _one_cell_map(model, **kw):
    d = dm.from_shapes((2.0, 2.0))
    return OccupancyMap.over(d, OccupancyConfig(model=model, resolution_m=0.1, tile_cells=8, **kw))


def test_thesis_model_on_one_beam_is_eqs_7_10_to_7_12():
    m = _one_cell_map("thesis", p_free=0.4, p_far=0.9, p_hit=1.0)
    update(m, (0.05, 1.05, 0.0), np.array([0.0]), np.array([1.0]), range_max=2.0, sigma=0.0)
    L, obs = m.dense()
    s = 0.1 * np.arange(11)  # cell centres along the beam, from the sensor's own cell
    expected = -np.log(thesis_l(s, 1.0, range_max=2.0, sigma=0.0, p_free=0.4, p_far=0.9, p_hit=1.0))
    np.testing.assert_allclose(L[10, :11], expected)
    assert expected[0] == pytest.approx(-math.log(0.4)) and expected[10] == 0.0  # the end cell: p_hit = 1
    assert obs[10, :11].all() and obs.sum() == 11
    # a no-return: l_u, the ramp up to s_max - sigma and p_a beyond
    m2 = _one_cell_map("thesis", p_free=0.4, p_far=0.9)
    update(m2, (0.05, 0.55, 0.0), np.array([0.0]), np.array([2.0]), range_max=2.0, sigma=0.1)
    L2, obs2 = m2.dense()
    s = 0.1 * np.arange(20)
    ramp = (0.9 - 0.4) / 2.0 * s + 0.4
    np.testing.assert_allclose(L2[5, :20], -np.log(np.where(s < 1.9, ramp, 0.9)))


def test_the_cell_holding_a_beams_end_is_hit_wherever_in_it_the_end_lies():
    """A wall face 0.07 m into a 0.1 m cell: the centre of the cell holding the end is nearer the
    sensor than z - sigma, yet the cell is hit (eq. 7.11's p_hit holds at s = z, which lies in it),
    not lowered as free; the cells before it take the ramp."""
    for z in (0.96, 1.02, 1.12):  # the end 0.01 m into cell 10, 0.07 m into it, 0.07 m into cell 11
        end = math.floor((0.05 + z) / 0.1)  # the cell holding the end (the sensor at x = 0.05 m)
        m = _one_cell_map("thesis", p_free=0.4, p_far=0.9, p_hit=1.0)
        update(m, (0.05, 1.05, 0.0), np.array([0.0]), np.array([z]), range_max=2.0, sigma=0.01)
        L, obs = m.dense()
        assert L[10, end] == 0.0 and obs[10, :end + 1].all() and obs.sum() == end + 1
        assert (L[10, :end] > 0).all()
        lo = _one_cell_map("log-odds")
        update(lo, (0.05, 1.05, 0.0), np.array([0.0]), np.array([z]), range_max=2.0, sigma=0.01)
        assert lo.dense()[0][10, end] == pytest.approx(0.85)


def test_log_odds_model_on_one_beam_with_clamping():
    m = _one_cell_map("log-odds")
    for k in range(10):
        update(m, (0.05, 1.05, 0.0), np.array([0.0]), np.array([1.0]), range_max=2.0)
        L, _ = m.dense()
        assert L[10, 0] == pytest.approx(max(-2.0, -0.4 * (k + 1)))
        assert L[10, 10] == pytest.approx(min(3.5, 0.85 * (k + 1)))
    p, obs = m.occupancy()
    assert p[10, 10] == pytest.approx(1 / (1 + math.exp(-3.5))) and p[0, 0] == 0.5 and not obs[0, 0]


def test_beams_of_one_scan_combine_by_the_largest_l():
    """Two beams of one scan reach the same cell: one ends there (p_hit), the other passes (a ramp
    value): the thesis's rule keeps p_hit; the log-odds rule calls it occupied."""
    for model in ("thesis", "log-odds"):
        m = _one_cell_map(model)
        # from (0.05, 0.05): beam 0 east ends at x = 0.53 (cell 5, 0.5 m from the sensor's cell centre);
        # beam 1 along the same line passes it on its way to 1.05
        update(m, (0.05, 0.05, 0.0), np.array([0.0, 0.0]), np.array([0.48, 1.0]), range_max=2.0)
        L, _ = m.dense()
        assert L[0, 5] == (0.0 if model == "thesis" else 0.85)
        assert L[0, 4] > 0 if model == "thesis" else L[0, 4] == -0.4


def test_scan_from_a_log_row_equals_the_simulators():
    from swarmmap.explore.lidar import LidarConfig, scan

    d = dm.builtin("two-obstacles")
    cfg = LidarConfig(beams=36, range_std_m=0.0)
    grid = GridGeometry.covering(d.origin_m, d.size_m, 0.01)
    ranges = scan(d.rasterize(grid), grid, [(0.2, 0.2, 0.3)], cfg)[0]
    sim = OccupancyMap.over(d, OccupancyConfig())
    update(sim, (0.2, 0.2, 0.3), cfg.angles(), ranges, range_max=cfg.range_max_m)
    row = {"x": 0.2, "y": 0.2, "theta": 0.3, "angle_min": cfg.angle_min, "angle_increment": cfg.angle_increment,
           "range_max": 2.0, "ranges": ranges.tolist()}
    log = OccupancyMap.over(d, OccupancyConfig())
    angles = row["angle_min"] + row["angle_increment"] * np.arange(len(row["ranges"]))
    update(log, (row["x"], row["y"], row["theta"]), angles, np.array(row["ranges"]), range_max=row["range_max"])
    np.testing.assert_array_equal(sim.dense()[0], log.dense()[0])


def _random_map(rng, domain, cells):
    m = OccupancyMap.over(domain, OccupancyConfig(resolution_m=0.1, tile_cells=8))
    for _ in range(cells):
        iy, ix = rng.integers(0, m.grid.shape[0]), rng.integers(0, m.grid.shape[1])
        t = m.tile(iy // 8, ix // 8)
        t.values[iy % 8, ix % 8] += rng.exponential()
        t.observed[iy % 8, ix % 8] = True
        t.touch()
    return m


def test_tile_tracked_exchange_equals_full_map_averaging(rng):
    d = dm.from_shapes((6.0, 4.0))
    a, b = _random_map(rng, d, 30), _random_map(rng, d, 30)
    La, oa = a.dense()
    Lb, ob = b.dense()
    exchange(a, b)
    for m in (a, b):
        L, o = m.dense()
        np.testing.assert_array_equal(L, 0.5 * (La + Lb))
        np.testing.assert_array_equal(o, oa | ob)
    assert exchange(a, b) == 0  # the maps agree now: no tile is touched
    key = next(iter(a.tiles))
    a.tiles[key].values[0, 0] += 1.0
    a.tiles[key].touch()
    assert exchange(a, b) == 1 and a.tiles[key].values[0, 0] == b.tiles[key].values[0, 0]  # only the changed one


def test_consensus_converges_to_the_geometric_mean(rng):
    """Theorem 7 / eq. 7.14 without new scans: random maximal matchings of a graph that is connected over
    time drive every map to the average of L, P to the geometric mean of the robots' P."""
    d = dm.from_shapes((2.0, 2.0))
    maps = [_random_map(rng, d, 15) for _ in range(6)]
    target = np.mean([m.dense()[0] for m in maps], axis=0)
    for _ in range(300):
        pos = rng.uniform(0, 2.0, (6, 2))  # robots move; within 1 m of each other they may pair
        for i, j in random_matching(pos, 1.0, rng=rng):
            exchange(maps[i], maps[j])
    for m in maps:
        np.testing.assert_allclose(m.dense()[0], target, atol=1e-9)


def test_random_matching_is_maximal_and_respects_the_range(rng):
    pos = rng.uniform(0, 5.0, (60, 2))
    pairs = random_matching(pos, 0.8, rng=3)
    assert pairs == random_matching(pos, 0.8, rng=3)
    used = [i for p in pairs for i in p]
    assert len(used) == len(set(used))
    assert all(np.linalg.norm(pos[i] - pos[j]) <= 0.8 for i, j in pairs)
    free = set(range(60)) - set(used)
    assert not any(np.linalg.norm(pos[i] - pos[j]) <= 0.8 for i in free for j in free if i < j)


def test_memory_grows_with_the_explored_area():
    d = dm.from_shapes((90.0, 80.0))
    m = OccupancyMap.over(d, OccupancyConfig(resolution_m=0.1))
    update(m, (45.0, 40.0, 0.0), np.linspace(-np.pi, np.pi, 72, endpoint=False), np.full(72, 1.5), range_max=2.0)
    assert m.memory_bytes() <= 4 * (64 * 64 * 9)  # a 3 m wide scan touches at most four 6.4 m tiles


def test_a_pool_that_grows_keeps_every_tile(rng):
    """Tiles live in a pool's arrays, which double when full: the maps of a pool made with room for
    one tile, through updates and exchanges, equal maps each in a pool of its own."""
    d = dm.builtin("two-obstacles")
    cfg = OccupancyConfig(resolution_m=0.05, tile_cells=8)
    grid = OccupancyMap.over(d, cfg).grid
    pool = TilePool(cfg.tile_cells, OccupancyMap.tile_shape(grid, cfg), capacity=1)
    shared = [OccupancyMap(grid, cfg, pool) for _ in range(3)]
    alone = [OccupancyMap(grid, cfg) for _ in range(3)]
    angles = np.linspace(-np.pi, np.pi, 36, endpoint=False)
    for k in range(10):
        pose, z = (*rng.uniform(0.1, 1.9, 2), 0.0), rng.uniform(0.1, 2.0, 36)
        for maps in (shared, alone):
            update(maps[k % 3], pose, angles, z, range_max=2.0)
            exchange(maps[k % 3], maps[(k + 1) % 3])
    assert len(pool.content) > 8 and pool.size == sum(len(m.tiles) for m in shared)
    for a, b in zip(shared, alone):
        np.testing.assert_array_equal(a.dense()[0], b.dense()[0])
        np.testing.assert_array_equal(a.dense()[1], b.dense()[1])


@pytest.mark.parametrize("model, tile", [("thesis", 6), ("log-odds", 6), ("thesis", 18), ("log-odds", 18)])
def test_batched_scans_and_stats_equal_one_map_at_a_time(rng, model, tile):
    """The exploration's batched path (every robot's scan in one kernel, the record step's counts of
    the changed tiles only) gives, to the bit, the maps and metrics of update() one map after another
    and of a fresh metrics() count, through updates and exchanges (which recount only the blocks of
    cells that changed); maps of 7 x 7 tiles of one block, or of 3 x 3 tiles of 3 x 3 blocks, the last
    row and column partial."""
    d = dm.builtin("two-obstacles")
    cfg = OccupancyConfig(model=model, resolution_m=0.05, tile_cells=tile)
    single = [OccupancyMap.over(d, cfg) for _ in range(4)]
    batched = OccupancyMap.swarm(single[0].grid, cfg, 4)
    free = ~d.rasterize(batched[0].grid)
    stats = SwarmStats(batched, free, threshold=0.8 if model == "thesis" else 0.5)
    angles = np.linspace(-np.pi, np.pi, 36, endpoint=False)
    for k in range(12):
        poses = np.column_stack([rng.uniform(0.1, 1.9, (4, 2)), rng.uniform(-np.pi, np.pi, 4)])
        ranges = rng.uniform(0.1, 1.2, (4, 36))
        ranges[:, ::7] = 1.0  # no-returns
        update_scans(batched, poses, angles, ranges, range_max=1.0, sigma=0.01)
        for m, pose, z in zip(single, poses, ranges):
            update(m, pose, angles, z, range_max=1.0, sigma=0.01)
        if k % 3 == 2:
            for maps in (batched, single):
                exchange(maps[0], maps[1])
                exchange(maps[2], maps[0])
        if k % 2:
            continue
        totals = stats()
        for m, s, row in zip(batched, single, totals):
            np.testing.assert_array_equal(m.dense()[0], s.dense()[0])
            np.testing.assert_array_equal(m.dense()[1], s.dense()[1])
            assert tuple(row) == m.metrics(free, threshold=stats.threshold) == s.metrics(free, threshold=stats.threshold)
    pool = batched[0].pool
    assert pool.changed[:pool.size].any()
    np.testing.assert_array_equal(stats(), stats())
    assert not pool.changed[:pool.size].any()  # nothing changed since the last call
