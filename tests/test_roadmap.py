import json

import networkx as nx
import numpy as np
import pytest

from swarmmap.domains import BUILTINS, builtin
from swarmmap.maps import roadmap, segment
from swarmmap.grid import GridGeometry


def _sources_distances(grid, squares):
    """Exact distances from every cell centre to the outer boundary (the four walls, one source) and to
    each square (slow reference), sorted per cell."""
    c = grid.centres()
    x, y = c[..., 0], c[..., 1]
    xmin, xmax, ymin, ymax = grid.bounds_m
    d = [np.minimum.reduce([x - xmin, xmax - x, y - ymin, ymax - y])]
    for x0, x1, y0, y1 in squares:
        dx = np.maximum.reduce([x0 - x, np.zeros_like(x), x - x1])
        dy = np.maximum.reduce([y0 - y, np.zeros_like(y), y - y1])
        d.append(np.hypot(dx, dy))
    return np.sort(np.stack(d), axis=0)


@pytest.mark.parametrize("squares", [[(0.8, 1.2, 0.8, 1.2)], [(0.3, 0.7, 0.5, 0.9), (1.2, 1.6, 1.0, 1.5)]])
def test_agvd_matches_geometric_gvd(squares):
    grid = GridGeometry.covering((0, 0), (2.0, 2.0), 0.02)
    c = grid.centres()
    occ = np.zeros(grid.shape, bool)
    for x0, x1, y0, y1 in squares:
        occ |= (c[..., 0] > x0) & (c[..., 0] < x1) & (c[..., 1] > y0) & (c[..., 1] < y1)
    seg = segment.segment_obstacles(np.where(occ, 0.0, 1.0), 0.5)
    a = roadmap.agvd(~occ, seg.labels, grid)
    d = _sources_distances(grid, squares)
    gap = d[1] - d[0]  # zero on the geometric GVD
    cell = 0.02
    # every AGVD cell is within one cell of the geometric GVD ...
    assert np.all(gap[a.cells] <= 2 * cell + 1e-9)
    # ... and every cell of the geometric GVD has an AGVD cell within one cell (8-neighbourhood)
    from scipy import ndimage

    near = ndimage.binary_dilation(a.cells, structure=np.ones((3, 3), bool))
    on_gvd = (gap < 0.25 * cell) & ~occ
    assert on_gvd.sum() > 20 and np.all(near[on_gvd])
    # clearance = distance to the nearest source (within half a cell)
    assert np.allclose(a.clearance_m[~occ], d[0][~occ], atol=0.5 * cell + 1e-9)


def test_an_empty_rectangle_has_no_diagram():
    """One source (the outer boundary) and no obstacle: no two fronts meet."""
    grid = GridGeometry.covering((0, 0), (2.0, 1.4), 0.02)
    free = np.ones(grid.shape, bool)
    a = roadmap.agvd(free, np.zeros(grid.shape, np.int64), grid)
    assert not a.cells.any() and roadmap.roadmap_graph(a).number_of_nodes() == 0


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
    assert nx.is_connected(g) and g.number_of_nodes() >= 4
    for _, d in g.nodes(data=True):
        assert {"x", "y", "clearance"} <= set(d)
    for u, v, d in g.edges(data=True):
        pts = np.array(json.loads(d["path"]))
        assert d["length_m"] == pytest.approx(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
        assert d["min_clearance_m"] > 0
    nx.write_graphml(g, tmp_path / "r.graphml")
    back = nx.read_graphml(tmp_path / "r.graphml")
    assert back.number_of_edges() == g.number_of_edges()


def _roadmap_of(d, cell_m):
    grid = GridGeometry.covering(d.origin_m, d.size_m, cell_m)
    occ = d.rasterize(grid)
    seg = segment.segment_obstacles(np.where(occ, 0.0, 1.0), 0.5)
    return roadmap.roadmap_graph(roadmap.agvd(~occ, seg.labels, grid), prune_m=0.1)


def _cycle_rank(g):
    return g.number_of_edges() - g.number_of_nodes() + nx.number_connected_components(g)


# The generated chapter-7 floor plans are left out: their room walls join the outer walls, one source
# of the AGVD (Algorithm 3), so its roadmap is only the loops round the holes (a medial axis would be
# needed for the corridors), and the cave's narrowest passages close on 0.1 m cells.
@pytest.mark.parametrize("name", [n for n in BUILTINS if builtin(n).size_m[0] > 1.5 and builtin(n).bitmap is None])
def test_roadmap_has_one_cycle_per_obstacle(name):
    """The GVD is a deformation retract of the free space: one independent cycle per hole, and one
    component (none in the empty domain, whose walls are one source)."""
    from swarmmap import domains as dm

    d = dm.builtin(name)
    g = _roadmap_of(d, 0.02 if d.size_m[0] < 5 else 0.1)
    holes = d.topology().betti1
    assert _cycle_rank(g) == holes
    assert nx.number_connected_components(g) == (1 if holes else 0) or (holes == 0 and g.number_of_nodes() <= 2)


@pytest.mark.parametrize("seed", range(8))
def test_roadmap_cycle_rank_on_random_domains(seed):
    from swarmmap.domains.testbed import random_domain

    r = random_domain(seed, obstacles=(1, 5), width_m=(0.1, 0.4), gap_m=0.2)
    g = _roadmap_of(r.domain, 0.02)
    assert _cycle_rank(g) == r.betti1 and nx.is_connected(g)


def test_roadmap_runs_no_edge_along_the_walls():
    """Walls and the obstacles on them are one source: no AGVD cell hugs a wall (the corner bisectors
    and the fronts between a wall and a blob on it are gone)."""
    from swarmmap import domains as dm

    d = dm.from_shapes((2.0, 2.0), obstacles=[[(1.95, 0.9), (2.0, 0.9), (2.0, 1.1), (1.95, 1.1)],
                                              [(0.8, 0.8), (1.2, 0.8), (1.2, 1.2), (0.8, 1.2)]])
    grid = GridGeometry.covering(d.origin_m, d.size_m, 0.02)
    occ = d.rasterize(grid)
    seg = segment.segment_obstacles(np.where(occ, 0.0, 1.0), 0.5)
    a = roadmap.agvd(~occ, seg.labels, grid)
    assert a.clearance_m[a.cells].min() > 0.1  # every roadmap cell well away from walls and blob
    assert _cycle_rank(roadmap.roadmap_graph(a)) == 1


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


def test_spurs_ending_near_an_obstacle_are_pruned_by_clearance():
    g = nx.Graph()
    for n, c in (("j", 0.3), ("a", 0.3), ("b", 0.3), ("tight", 0.02), ("open", 0.2)):
        g.add_node(n, clearance=c)
    for n in ("a", "b", "tight", "open"):
        g.add_edge("j", n, length_m=0.5)
    roadmap._prune_spurs(g, 0.1, 0.04)
    assert set(g.nodes) == {"j", "a", "b", "open"}


@pytest.mark.parametrize("seed", range(4))
def test_one_centre_per_obstacle_decides_as_every_obstacle_cell_does(seed, monkeypatch):
    """The empty-cycle test samples one cell of each 4-connected obstacle component; the roadmap
    is the one the test of every obstacle cell's centre gives (the slow reference, patched in)."""
    from swarmmap.domains.testbed import random_domain

    d = random_domain(seed, obstacles=(1, 5), width_m=(0.1, 0.4), gap_m=0.2).domain
    fast = _roadmap_of(d, 0.02)
    import scipy.ndimage

    fast_break = roadmap._break_empty_cycles

    def every_cell(mask, *args, **kwargs):  # each obstacle cell its own component
        return np.where(mask, np.arange(1, mask.size + 1).reshape(mask.shape), 0), int(mask.sum())

    def slow_break(road, a):
        with monkeypatch.context() as m:
            m.setattr(scipy.ndimage, "label", every_cell)
            fast_break(road, a)

    monkeypatch.setattr(roadmap, "_break_empty_cycles", slow_break)
    slow = _roadmap_of(d, 0.02)
    assert sorted(fast.edges) == sorted(slow.edges)
