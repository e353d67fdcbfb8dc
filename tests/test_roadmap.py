import json

import networkx as nx
import numpy as np
import pytest

from swarmmap import roadmap, segment
from swarmmap.errors import ParameterError
from swarmmap.grid import GridGeometry


def _sources_distances(grid, square):
    """Exact distances from every cell centre to each wall and to the square (slow reference)."""
    c = grid.centres()
    x, y = c[..., 0], c[..., 1]
    xmin, xmax, ymin, ymax = grid.bounds_m
    d = [x - xmin, xmax - x, y - ymin, ymax - y]
    if square is not None:
        x0, x1, y0, y1 = square
        dx = np.maximum.reduce([x0 - x, np.zeros_like(x), x - x1])
        dy = np.maximum.reduce([y0 - y, np.zeros_like(y), y - y1])
        d.append(np.hypot(dx, dy))
    return np.sort(np.stack(d), axis=0)


@pytest.mark.parametrize("square", [None, (0.8, 1.2, 0.8, 1.2)])
def test_agvd_matches_geometric_gvd(square):
    grid = GridGeometry.covering((0, 0), (2.0, 1.4) if square is None else (2.0, 2.0), 0.02)
    occ = np.zeros(grid.shape, bool)
    if square is not None:
        c = grid.centres()
        x0, x1, y0, y1 = square
        occ = (c[..., 0] > x0) & (c[..., 0] < x1) & (c[..., 1] > y0) & (c[..., 1] < y1)
    seg = segment.segment_obstacles(np.where(occ, 0.0, 1.0), 0.5)
    a = roadmap.agvd(~occ, seg.labels, grid)
    d = _sources_distances(grid, square)
    gap = d[1] - d[0]  # zero on the geometric GVD
    cell = 0.02
    # every AGVD cell is within one cell of the geometric GVD ...
    assert np.all(gap[a.cells] <= 2 * cell + 1e-9)
    # ... and every cell of the geometric GVD has an AGVD cell within one cell (8-neighbourhood)
    from scipy import ndimage

    near = ndimage.binary_dilation(a.cells, structure=np.ones((3, 3), bool))
    on_gvd = (gap < 0.25 * cell) & ~occ
    assert on_gvd.sum() > 50 and np.all(near[on_gvd])
    # clearance = distance to the nearest source (within half a cell)
    assert np.allclose(a.clearance_m[~occ], d[0][~occ], atol=0.5 * cell + 1e-9)


@pytest.fixture(scope="module")
def demo_map():
    grid = GridGeometry.covering((0, 0), (2.0, 2.0), 0.02)
    c = grid.centres()
    occ = ((np.abs(c[..., 0] - 0.6) < 0.25) | (np.abs(c[..., 0] - 1.4) < 0.25)) & (np.abs(c[..., 1] - 1.0) < 0.4)
    seg = segment.segment_obstacles(np.where(occ, 0.0, 1.0), 0.5)
    a = roadmap.agvd(~occ, seg.labels, grid)
    return grid, occ, a, roadmap.roadmap_graph(a, prune_m=0.1)


def test_graph_attributes_and_graphml_round_trip(tmp_path, demo_map):
    grid, occ, a, g = demo_map
    assert nx.is_connected(g) and g.number_of_nodes() > 4
    for _, d in g.nodes(data=True):
        assert {"x", "y", "clearance"} <= set(d)
    for u, v, d in g.edges(data=True):
        pts = np.array(json.loads(d["path"]))
        assert d["length_m"] == pytest.approx(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
        assert d["min_clearance_m"] > 0
    nx.write_graphml(g, tmp_path / "r.graphml")
    back = nx.read_graphml(tmp_path / "r.graphml")
    assert back.number_of_edges() == g.number_of_edges()


def test_routes_never_cross_an_obstacle(rng, demo_map):
    grid, occ, a, g = demo_map
    free = ~occ
    done = 0
    while done < 20:
        s, t = rng.uniform(0.05, 1.95, (2, 2))
        if not (free[grid.to_index(s)] and free[grid.to_index(t)]):
            continue
        r = roadmap.plan_route(g, free, a.clearance_m, grid, s, t)
        p = r["points"]
        dense = np.concatenate([u + np.linspace(0, 1, 50)[:, None] * (v - u) for u, v in zip(p[:-1], p[1:])])
        iy, ix = grid.to_index(dense)
        assert free[iy, ix].all()
        assert r["length_m"] >= np.linalg.norm(t - s) - 1e-9 and r["min_clearance_m"] >= 0
        done += 1
    with pytest.raises(ParameterError, match="start"):
        roadmap.plan_route(g, free, a.clearance_m, grid, (0.6, 1.0), (0.1, 0.1))


def test_geojson_is_a_linestring(demo_map):
    grid, occ, a, g = demo_map
    r = roadmap.plan_route(g, ~occ, a.clearance_m, grid, (0.1, 0.1), (1.9, 1.9))
    gj = roadmap.route_geojson(r)
    assert gj["geometry"]["type"] == "LineString" and gj["geometry"]["coordinates"][0] == [0.1, 0.1]
    assert r["min_clearance_m"] > 0.05  # the route follows the roadmap, away from the blocks
