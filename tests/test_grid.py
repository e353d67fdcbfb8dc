import numpy as np
import pytest

from swarmmap.errors import DomainError
from swarmmap.grid import GridGeometry


@pytest.fixture
def grid():
    return GridGeometry(origin_m=(-1.0, 2.0), cell_m=(0.5, 0.25), shape=(4, 6))


def test_extent_and_centres(grid):
    assert grid.size_m == (3.0, 1.0)
    assert grid.bounds_m == (-1.0, 2.0, 2.0, 3.0)
    c = grid.centres()
    assert c.shape == (4, 6, 2)
    np.testing.assert_allclose(c[0, 0], [-0.75, 2.125])
    np.testing.assert_allclose(c[-1, -1], [1.75, 2.875])


def test_index_zero_last_and_outside(grid):
    iy, ix = grid.to_index([[-1.0, 2.0], [2.0, 3.0], [1.99, 2.99], [-0.51, 2.26]])
    assert list(iy) == [0, 3, 3, 1]
    assert list(ix) == [0, 5, 5, 0]
    with pytest.raises(DomainError, match="outside the grid"):
        grid.to_index([[2.01, 2.5]])
    with pytest.raises(DomainError, match="outside the grid"):
        grid.to_index([[0.0, 1.999]])
    iy, ix, inside = grid.to_index([[2.01, 2.5], [0.0, 2.5], [np.nan, 2.5]], outside="mask")
    assert inside.tolist() == [False, True, False]
    assert (0 <= iy).all() and (iy < 4).all() and (0 <= ix).all() and (ix < 6).all()


def test_to_world_round_trip(grid):
    iy, ix = np.meshgrid(np.arange(4), np.arange(6), indexing="ij")
    back = grid.to_index(grid.to_world(iy, ix))
    assert (back[0] == iy).all() and (back[1] == ix).all()
    with pytest.raises(DomainError):
        grid.to_world(4, 0)
    with pytest.raises(DomainError):
        grid.to_world(0, -1)


def test_covering_spans_exactly():
    g = GridGeometry.covering((0, 0), (2.0, 1.0), 0.03)
    assert g.shape == (33, 67)
    np.testing.assert_allclose(g.size_m, (2.0, 1.0))


@pytest.mark.parametrize("kw", [dict(cell_m=(0.0, 1.0), shape=(2, 2)), dict(cell_m=(1.0, 1.0), shape=(0, 2))])
def test_invalid_grid(kw):
    with pytest.raises(DomainError):
        GridGeometry(origin_m=(0, 0), **kw)
