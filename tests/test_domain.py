import numpy as np
import pytest

from swarmmap import domains as dm
from swarmmap.errors import DomainError
from swarmmap.grid import GridGeometry


@pytest.mark.parametrize("name", list(dm.BUILTINS))
def test_builtin_topology(name):
    spec = dm.BUILTINS[name]
    d = spec.make()
    topo = d.topology()
    assert (topo.betti0, topo.betti1) == (spec.betti0, spec.betti1)
    # also on a coarse grid: gaps of two sensing diameters (>= 0.24 m) survive 0.02 m cells
    if d.size_m[0] == 2.0 and name != "five-small-squares":
        coarse = d.topology(GridGeometry.covering(d.origin_m, d.size_m, 0.02))
        assert (coarse.betti0, coarse.betti1) == (spec.betti0, spec.betti1)


def test_two_obstacles_is_the_demo_domain():
    t = dm.builtin("two-obstacles").topology()
    assert (t.betti0, t.betti1) == (1, 2)


@pytest.mark.parametrize("name", ["one-obstacle", "two-obstacles", "three-obstacles", "four-obstacles"])
def test_gaps_are_two_sensing_diameters(name):
    # every free point within 0.12 m (2 x r, r = 0.06 m) of an obstacle is farther from the others
    from scipy import ndimage

    d = dm.builtin(name)
    g = GridGeometry.covering(d.origin_m, d.size_m, 0.005)
    occ = d.rasterize(g)
    labels, n = ndimage.label(occ[1:-1, 1:-1] if False else occ)
    # distance from each free cell to each obstacle (walls count as one more obstacle)
    walls = np.zeros_like(occ)
    walls[0, :] = walls[-1, :] = walls[:, 0] = walls[:, -1] = True
    dists = [ndimage.distance_transform_edt(~(labels == k)) * 0.005 for k in range(1, n + 1)]
    dists.append(ndimage.distance_transform_edt(~walls) * 0.005)
    dists = np.sort(np.stack(dists), axis=0)
    # the second-nearest obstacle is never within 0.24 m of a point that touches the nearest
    touching = dists[0] < 0.006
    assert dists[1][touching].min() >= 0.24 - 0.01


def test_is_free_vectorised_shapes():
    d = dm.builtin("complex-20m")
    pts = np.array([[[1.0, 1.0], [8.0, 10.0]], [[10.0, 10.0], [4.0, 15.0]], [[-1.0, 5.0], [20.0, 20.0]]])
    free = d.is_free(pts)
    assert free.shape == (3, 2)
    # (10, 10) is in the 0.4 m gap; (20, 20) is the closed corner of the rectangle
    assert free.tolist() == [[True, False], [True, False], [False, True]]


@pytest.mark.parametrize("name", ["cave-16m", "office-40x30m"])
def test_a_bitmaps_raster_equals_its_cells_tested_one_by_one(rng, name):
    """rasterize() of a bitmap domain tests rows and columns apart; the cells must be those of
    is_free() at every cell centre, on grids finer and coarser than the bitmap, shifted past its edges."""
    d = dm.builtin(name)
    for _ in range(6):
        cell = rng.uniform(0.01, 0.3)
        origin = (d.origin_m[0] + rng.uniform(-1.0, 1.0), d.origin_m[1] + rng.uniform(-1.0, 1.0))
        g = GridGeometry.covering(origin, (d.size_m[0] * rng.uniform(0.5, 1.2), d.size_m[1] * rng.uniform(0.5, 1.2)),
                                  cell)
        occ = d.rasterize(g)
        np.testing.assert_array_equal(occ, ~d.is_free(g.centres()))
        assert occ.any() and not occ.all()


def test_point_in_polygon_against_area(rng):
    tri = np.array([[0.3, 0.3], [0.7, 0.3], [0.5, 0.7]])
    pts = rng.uniform(0, 1, size=(200_000, 2))
    frac = dm.points_in_polygon(pts, tri).mean()
    assert frac == pytest.approx(0.08, abs=0.002)  # area of the triangle = 0.4 * 0.4 / 2


def test_circle_and_polygon_from_shapes():
    d = dm.from_shapes((4, 3), obstacles=[[[1, 1], [2, 1], [2, 2]]], circles=[[3, 1.5, 0.5]], origin_m=(10, 20))
    assert d.bounds_m == (10, 14, 20, 23)
    assert not d.is_free([13.0, 21.5]) and d.is_free([13.0, 22.2]) and not d.is_free([11.9, 21.1])
    assert d.topology().betti1 == 2


def test_holes_touching_diagonally_and_walls():
    occ = np.zeros((9, 9), bool)
    occ[2, 2] = occ[3, 3] = True  # diagonal pair: one 8-connected obstacle
    occ[6, 6] = True
    occ[0, 4] = True  # touches the wall: not a hole
    t = dm.topology_of_occupancy(occ)
    assert (t.betti0, t.betti1) == (1, 2)
    occ[:, 4] = True  # a wall splitting the free space
    assert dm.topology_of_occupancy(occ).betti0 == 2


@pytest.mark.parametrize("bad, match", [
    (dict(size_m=(0, 1)), "size_m"),
    (dict(size_m=(1, 1), obstacles=[[[0.1, 0.1], [0.2, 0.2]]]), r"obstacles\[0\]"),
    (dict(size_m=(1, 1), obstacles=[[[0.1, 0.1], [0.2, 0.2], [1.5, 0.2]]]), "outside"),
    (dict(size_m=(1, 1), circles=[[0.5, 0.5, 0.0]]), r"circles\[0\]"),
])
def test_bad_shapes(bad, match):
    size = bad.pop("size_m")
    with pytest.raises(DomainError, match=match):
        dm.from_shapes(size, **bad)


def test_unknown_builtin():
    with pytest.raises(DomainError, match="not built in"):
        dm.builtin("moon")


def test_segment_hits_rectangle():
    b = (0, 2, 0, 2)
    assert not dm.segment_hits_rectangle((-0.5, -0.5), (2.5, -0.5), b, infinite=True)
    assert dm.segment_hits_rectangle((-0.5, -0.5), (2.5, 2.5), b)
    assert not dm.segment_hits_rectangle((-0.5, -0.5), (-0.1, 0.5), b)
    assert dm.segment_hits_rectangle((-0.5, -0.5), (-0.1, 0.5), b, infinite=True)


def test_builtin_transmitters_line_misses_domain():
    for name, spec in dm.BUILTINS.items():
        d = spec.make()
        assert len(d.transmitters) == 2, name
        a, b = (t.position_m for t in d.transmitters)
        assert not d.contains(np.array([a, b])).any()
        assert not dm.segment_hits_rectangle(a, b, d.bounds_m, infinite=True), name
