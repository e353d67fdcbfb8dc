"""The random test bed: its domains' topology is known by construction."""
import pytest

from swarmmap.errors import ParameterError
from swarmmap.grid import GridGeometry
from swarmmap.domains.testbed import OBSTACLE_KINDS, random_domain


@pytest.mark.parametrize("seed", range(12))
def test_random_domains_have_one_hole_per_obstacle(seed):
    r = random_domain(seed, obstacles=(0, 6), width_m=(0.08, 0.3), gap_m=0.1, wall_gap_m=0.05)
    topo = r.domain.topology(GridGeometry.covering((0, 0), r.domain.size_m, 0.005))
    assert (topo.betti0, topo.betti1) == (r.betti0, r.betti1) == (1, len(r.kinds))


@pytest.mark.parametrize("kind", OBSTACLE_KINDS)
def test_every_kind_has_its_thickness(kind):
    """Each obstacle's minimum thickness is its drawn width: the largest inscribed disc has that diameter."""
    from scipy import ndimage

    r = random_domain(3, obstacles=1, width_m=(0.3, 0.3), kinds=(kind,))
    assert r.kinds == (kind,) and r.widths_m == (0.3,)
    grid = GridGeometry.covering((0, 0), r.domain.size_m, 0.002)
    occ = r.domain.rasterize(grid)
    inscribed = 2 * ndimage.distance_transform_edt(occ, sampling=0.002).max()
    assert inscribed == pytest.approx(0.3, abs=0.01)


def test_same_seed_same_domain_and_bad_options():
    a, b = random_domain(5), random_domain(5)
    assert a.kinds == b.kinds and [p.tolist() for p in a.domain.polygons] == [p.tolist() for p in b.domain.polygons]
    assert a.domain.circles == b.domain.circles
    with pytest.raises(ParameterError, match="gap_m"):
        random_domain(1, gap_m=0.0)
    with pytest.raises(ParameterError, match="kinds"):
        random_domain(1, kinds=("star",))


def test_true_clearance_and_boundary_error_closed_forms():
    from swarmmap import domains as dm
    from swarmmap.maps.truth import boundary_error, true_clearance

    d = dm.from_shapes((2.0, 2.0), obstacles=[[(0.8, 0.8), (1.2, 0.8), (1.2, 1.2), (0.8, 1.2)]])
    fine, c = true_clearance(d, cell_m=0.005)
    at = lambda x, y: c[fine.to_index((x, y))]  # noqa: E731
    assert at(1.0, 1.0) == pytest.approx(-0.2, abs=0.005)  # the square's centre, 0.2 m deep
    assert at(1.0, 0.5) == pytest.approx(0.3, abs=0.005)  # below the square: 0.3 m to it, 0.5 m to the wall
    assert at(0.1, 1.9) == pytest.approx(0.1, abs=0.005)  # a corner: 0.1 m to both walls
    grid = GridGeometry.covering((0, 0), (2.0, 2.0), 0.02)
    truth = d.rasterize(grid)
    assert boundary_error(truth, grid, d) == 0.0  # the truth as its own estimate
    shrunk = truth.copy()
    shrunk[truth] = False
    shrunk[45:55, 45:55] = True  # a 0.2 m square estimated for the 0.4 m one
    assert boundary_error(shrunk, grid, d) == pytest.approx(0.1 * 2 ** 0.5, abs=0.03)  # corner to corner


def test_visited_topology_merges_obstacles_whose_gap_nobody_crossed():
    """Two squares 0.2 m apart: a ring of true positions round both sees one hole, one more path
    through the gap two; a log without truth is refused."""
    import numpy as np

    from swarmmap import domains as dm
    from swarmmap.poselog import PoseLog
    from swarmmap.maps.truth import visited_topology

    sq = lambda x0: [(x0, 0.8), (x0 + 0.4, 0.8), (x0 + 0.4, 1.2), (x0, 1.2)]  # noqa: E731
    d = dm.from_shapes((2.0, 2.0), obstacles=[sq(0.5), sq(1.1)])
    grid = GridGeometry.covering((0, 0), (2.0, 2.0), 0.02)
    s = np.linspace(0, 1, 2000, endpoint=False)
    ring = np.concatenate([np.column_stack([0.2 + 1.6 * s, np.full_like(s, 0.3)]),
                           np.column_stack([np.full_like(s, 1.8), 0.3 + 1.4 * s]),
                           np.column_stack([1.8 - 1.6 * s, np.full_like(s, 1.7)]),
                           np.column_stack([np.full_like(s, 0.2), 1.7 - 1.4 * s])])
    gap = np.column_stack([np.full(400, 1.0), np.linspace(0.3, 1.7, 400)])

    def log(xy):
        n = len(xy)
        return PoseLog.from_arrays(robot=np.zeros(n, np.int64), t=np.arange(n, dtype=float), x=xy[:, 0], y=xy[:, 1],
                                   cxx=np.full(n, 1e-4), cxy=np.zeros(n), cyy=np.full(n, 1e-4),
                                   true_x=xy[:, 0], true_y=xy[:, 1])

    assert d.topology(grid).betti1 == 2
    occ = d.rasterize(grid)
    one = visited_topology(log(ring), occ, grid, step_m=0.01)
    assert (one.betti0, one.betti1) == (1, 1)  # the squares are one hole, the unvisited middle no extra one
    two = visited_topology(log(np.concatenate([ring, gap])), occ, grid, step_m=0.01)
    assert (two.betti0, two.betti1) == (1, 2)
    half = gap[gap[:, 1] < 1.0]  # into the gap and back, never through
    assert visited_topology(log(np.concatenate([ring, half])), occ, grid, step_m=0.01).betti1 == 1
    bare = PoseLog.from_arrays(robot=np.zeros(1, np.int64), t=np.zeros(1), x=[1.0], y=[0.3], cxx=[1e-4], cxy=[0.0],
                               cyy=[1e-4])
    with pytest.raises(ParameterError, match="true positions"):
        visited_topology(bare, occ, grid, step_m=0.1)
