"""Routes with a clearance: checked against the true geometry, not the planner's own raster."""
import numpy as np
import pytest

from swarmmap import domains as dm
from swarmmap.maps import roadmap, segment
from swarmmap.errors import ParameterError
from swarmmap.grid import GridGeometry
from swarmmap.maps.plan import RoutePlanner

BLOCKS = [(0.35, 0.85, 0.6, 1.4), (1.15, 1.65, 0.6, 1.4)]  # the two-obstacle domain, m


def _true_clearance(points):
    """Exact distance (m) from points (n, 2) to the two blocks and the walls of [0, 2]^2 (negative inside a block)."""
    x, y = points[:, 0], points[:, 1]
    d = np.minimum.reduce([x, 2 - x, y, 2 - y])
    for x0, x1, y0, y1 in BLOCKS:
        dx = np.maximum.reduce([x0 - x, np.zeros_like(x), x - x1])
        dy = np.maximum.reduce([y0 - y, np.zeros_like(y), y - y1])
        out = np.hypot(dx, dy)
        inside = (dx == 0) & (dy == 0)
        depth = np.minimum.reduce([x - x0, x1 - x, y - y0, y1 - y])
        d = np.minimum(d, np.where(inside, -depth, out))
    return d


@pytest.fixture(scope="module")
def planner():
    """The planner of the true two-obstacle map on 2 cm cells."""
    d = dm.builtin("two-obstacles")
    grid = GridGeometry.covering(d.origin_m, d.size_m, 0.02)
    occ = d.rasterize(grid)
    seg = segment.segment_obstacles(np.where(occ, 0.0, 1.0), 0.5)
    a = roadmap.agvd(~occ, seg.labels, grid)
    return RoutePlanner.build(a.clearance_m, a.cells, grid)


def _dense(points):
    return np.concatenate([a + np.linspace(0, 1, 100)[:, None] * (b - a) for a, b in zip(points[:-1], points[1:])])


@pytest.mark.parametrize("clearance", [0.0, 0.05, 0.1, 0.15])
def test_routes_keep_the_clearance_from_the_true_obstacles(planner, rng, clearance):
    """300 random queries whose ends keep C: every point of every route keeps C from the true blocks and
    walls, to within half a cell (the map is the truth rasterised on 2 cm cells)."""
    done = 0
    while done < 75:
        s, t = rng.uniform(0.0, 2.0, (2, 2))
        if _true_clearance(np.array([s, t])).min() < clearance + 0.03:
            continue
        r = planner.plan(s, t, clearance_m=clearance)
        true = _true_clearance(_dense(r.points))
        assert true.min() >= clearance - 0.01, (s, t, true.min())
        assert r.min_clearance_m >= clearance and np.allclose(r.points[[0, -1]], [s, t])
        assert r.length_m >= np.linalg.norm(t - s) - 1e-9
        done += 1


def test_safest_keeps_at_least_the_shortests_clearance(planner, rng):
    for _ in range(30):
        s, t = rng.uniform(0.1, 1.9, (2, 2))
        if _true_clearance(np.array([s, t])).min() < 0.08:
            continue
        short = planner.plan(s, t, clearance_m=0.05)
        safe = planner.plan(s, t, clearance_m=0.05, mode="safest")
        assert safe.min_clearance_m >= short.min_clearance_m - 1e-12
        assert safe.length_m >= short.length_m - 1e-9
        assert safe.min_clearance_m == pytest.approx(planner.best_clearance(s, t), abs=1e-12) or \
            safe.min_clearance_m > planner.best_clearance(s, t)


def test_the_gap_between_the_blocks_limits_the_clearance(planner):
    """Between the blocks (x = 0.85-1.15) a route from below to above keeps at most 0.15 m there,
    around them 0.175 m (the gaps to the side walls are 0.35 m wide); the planner's lower bounds are
    at most a cell's half diagonal (0.014 m) and the cell quantisation below."""
    s, t = (1.0, 0.3), (1.0, 1.7)
    best = planner.best_clearance(s, t)
    assert 0.15 <= best <= 0.175
    r = planner.plan(s, t, clearance_m=0.1)
    assert r.length_m == pytest.approx(1.4, abs=0.02)  # straight up through the gap
    detour = planner.plan(s, t, clearance_m=0.145)  # more than the gap keeps
    assert detour.length_m > 2.0 and _true_clearance(_dense(detour.points)).min() >= 0.145
    with pytest.raises(ParameterError, match=r"clearance_m = 0.2: expected at most 0\.1[5-7]\d m, the largest"):
        planner.plan((1.0, 0.25), (1.0, 1.75), clearance_m=0.2)


@pytest.mark.parametrize("start, kw, match", [
    ((0.6, 1.0), {}, r"start = \[0.6, 1.0\]: expected a free point"),
    ((2.5, 1.0), {}, r"start = \[2.5, 1.0\]: expected a point of the map \[0, 2\] x \[0, 2\] m"),
    ((0.3, 1.0), {"clearance_m": 0.1}, r"start = \[0.3, 1.0\]: expected a point at least the clearance 0.1 m"),
    ((0.2, 0.2), {"clearance_m": -0.1}, r"clearance_m = -0.1: expected a clearance >= 0"),
    ((0.2, 0.2), {"mode": "fastest"}, r"mode = 'fastest'"),
])
def test_bad_queries_name_the_value(planner, start, kw, match):
    with pytest.raises(ParameterError, match=match):
        planner.plan(start, (1.8, 1.8), **kw)


def test_route_geojson_and_corridor(planner):
    r = planner.plan((0.1, 0.1), (1.9, 1.9), clearance_m=0.05, mode="safest")
    gj = r.geojson()
    assert gj["geometry"]["type"] == "LineString" and gj["geometry"]["coordinates"][0] == [0.1, 0.1]
    assert gj["properties"]["mode"] == "safest" and gj["properties"]["clearance_requested_m"] == 0.05
    corridor = r.corridor(planner.grid)
    cells = planner.grid.to_index(r.points)
    assert corridor[cells].all() and 0 < corridor.mean() < 0.5


@pytest.mark.parametrize("which", ["two-obstacles", "random"])
def test_routes_on_estimated_maps_keep_c_minus_the_maps_error_from_the_truth(which):
    """On a map the robots made (section-5.7 settings), routes between points that keep C from every
    true obstacle never come closer to one than C minus the map's boundary error, and never cross one."""
    from swarmmap.maps.stage import MappingConfig, make_maps
    from swarmmap.sim import LocalizationConfig, SwarmConfig, simulate
    from swarmmap.domains.testbed import random_domain
    from swarmmap.maps.truth import boundary_error, true_clearance

    d = dm.builtin("two-obstacles") if which == "two-obstacles" else random_domain(3).domain
    sim = simulate(d, SwarmConfig(), LocalizationConfig(), rng=5)
    grid = GridGeometry.covering(d.origin_m, d.size_m, 0.02)
    maps = make_maps(sim.log, grid, MappingConfig(methods=("topological",)))
    planner = RoutePlanner.build(maps.agvd.clearance_m, maps.agvd.cells, grid)
    fine, true = true_clearance(d)
    err = boundary_error(maps.occupied, grid, d)
    c, rng, planned = 0.1, np.random.default_rng(9), 0
    while planned < 60:
        s, t = rng.uniform(0.0, 2.0, (2, 2))
        if true[fine.to_index(np.array([s, t]))].min() < c:
            continue
        try:
            r = planner.plan(s, t, clearance_m=c, mode=("shortest", "safest")[planned % 2])
        except ParameterError:
            continue  # an end nearer than C to an estimated obstacle: refused, not planned
        got = true[fine.to_index(_dense(r.points))].min()
        assert got >= c - err and got > 0, (s, t, got, err)
        planned += 1
    assert err < 0.1
