import json

import networkx as nx
import numpy as np
import pytest

from swarmmap import roadmap, segment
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


def _truth_roadmap(name, prune_m=0.1):
    from swarmmap import domain as dm

    d = dm.builtin(name)
    grid = GridGeometry.covering(d.origin_m, d.size_m, 0.02)
    occ = d.rasterize(grid)
    seg = segment.segment_obstacles(np.where(occ, 0.0, 1.0), 0.5)
    return d, roadmap.roadmap_graph(roadmap.agvd(~occ, seg.labels, grid), prune_m=prune_m)


def _cycle_rank(g):
    return g.number_of_edges() - g.number_of_nodes() + nx.number_connected_components(g)


@pytest.mark.parametrize("name", ["one-obstacle", "two-obstacles", "four-obstacles"])
def test_roadmap_has_one_cycle_per_obstacle(name):
    """The GVD is a deformation retract of the free space: one independent cycle per hole."""
    d, g = _truth_roadmap(name)
    assert nx.is_connected(g) and _cycle_rank(g) == d.topology().betti1


@pytest.mark.xfail(strict=True, reason="2 x 2 blocks of AGVD cells close spurious 0.08 m cycles (ranks 4, 11, 1 "
                                       "against 3, 5, 0); the route issue (22) rebuilds the roadmap")
@pytest.mark.parametrize("name", ["three-obstacles", "five-small-squares", "empty"])
def test_roadmap_cycle_rank_on_the_other_domains(name):
    d, g = _truth_roadmap(name)
    assert _cycle_rank(g) == d.topology().betti1


def test_spur_pruning_removes_short_leaves_at_junctions_only():
    g = nx.Graph()
    g.add_edge("j", "a", length_m=1.0)
    g.add_edge("j", "b", length_m=1.0)
    g.add_edge("j", "short", length_m=0.05)  # a short spur at a junction: pruned
    g.add_edge("j", "long", length_m=0.15)  # longer than prune_m: kept
    g.add_edge("a", "tip", length_m=0.05)  # short, but "a" is no junction (degree 2): kept
    roadmap._prune_spurs(g, 0.1)
    assert set(g.nodes) == {"j", "a", "b", "long", "tip"}
    h = nx.Graph([("j", "a"), ("j", "b"), ("j", "c")])
    nx.set_edge_attributes(h, 0.01, "length_m")
    roadmap._prune_spurs(h, 0.0)  # prune_m = 0 prunes nothing
    assert h.number_of_nodes() == 4
