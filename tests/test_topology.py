import numpy as np
import pytest

from swarmmap import topology as tp
from swarmmap.grid import GridGeometry


def _grid(occ):
    """p_f = 1 on free cells, 0 on obstacles."""
    return np.where(occ, 0.0, 1.0)


def _annulus(n=40):
    occ = np.zeros((n, n), bool)
    occ[15:25, 15:25] = True
    return occ


def test_annulus_and_two_holes():
    p = tp.grid_persistence(_grid(_annulus()))
    assert (p.betti(0), p.betti(1)) == (1, 1)
    occ = np.zeros((40, 60), bool)
    occ[10:20, 10:20] = True
    occ[15:30, 35:50] = True
    p = tp.grid_persistence(_grid(occ))
    assert (p.betti(0), p.betti(1)) == (1, 2)
    occ[:, 28:31] = True  # a wall splits the free space
    p = tp.grid_persistence(_grid(occ))
    assert (p.betti(0), p.betti(1)) == (2, 2)


def test_holes_touching_diagonally_8_vs_4_connectivity():
    occ = np.zeros((12, 12), bool)
    occ[4:6, 4:6] = True
    occ[6:8, 6:8] = True  # touches the first block at one corner
    # 8-connected free space (the section-5.4.1 complex) slips between them: two holes
    assert tp.grid_persistence(_grid(occ)).betti(1) == 2
    assert tp.flag_persistence(_grid(occ)).betti(1) == 2
    # the V-construction joins free vertices 4-wise only: one hole
    v = tp.cubical_persistence(1.0 - _grid(occ), construction="V")
    assert v.betti(1) == 1


def test_cubical_and_flag_constructions_agree(rng):
    for _ in range(5):
        p = rng.random((25, 30))
        p[8:14, 8:14] *= 0.1
        a, b = tp.grid_persistence(p), tp.flag_persistence(p)
        for dim in (0, 1):
            np.testing.assert_allclose(np.sort(a.bars(dim), axis=0), np.sort(b.bars(dim), axis=0))


def test_delta_opt_on_synthetic_noise(rng):
    occ = np.zeros((60, 60), bool)
    occ[10:25, 10:25] = occ[35:50, 30:55] = True
    noise = rng.uniform(0.0, 0.3, occ.shape)
    p = np.where(occ, 0.0, 1.0 - noise)
    pers = tp.grid_persistence(p)
    assert (pers.betti(0), pers.betti(1)) == (1, 2)
    assert 0.1 < pers.delta_opt <= 0.3 + 1e-12
    assert pers.alpha_opt == pytest.approx(1 - pers.delta_opt)
    # obstacle cells all have p_f below the threshold, free cells above it
    assert np.all(p[occ] < pers.alpha_opt) and np.all(p[~occ] >= pers.alpha_opt)


def test_empty_bars_are_shaped():
    pers = tp.grid_persistence(np.ones((5, 5)))
    assert pers.bars(1).shape == (0, 2) and pers.betti(0) == 1 and pers.delta_opt == 0.1


@pytest.mark.parametrize("complex_", ["rips", "alpha"])
def test_rips_counts_the_hole(complex_):
    grid = GridGeometry.covering((0, 0), (2.0, 2.0), 0.02)
    occ = np.zeros((100, 100), bool)
    occ[35:65, 35:65] = True  # a 0.6 m square: larger than 3 Delta
    pers, marks, delta = tp.rips_persistence(_grid(occ), grid, samples=8000, landmarks=400, complex_=complex_, rng=3)
    assert (pers.betti(0), pers.betti(1)) == (1, 1)
    assert len(marks) == 400 and 0 < delta < 0.2


def test_maxmin_landmarks_cover(rng):
    pts = rng.random((2000, 2))
    marks, delta = tp.maxmin_landmarks(pts, 100, rng=0)
    d = np.min(np.linalg.norm(pts[:, None] - marks[None], axis=2), axis=1)
    assert d.max() == pytest.approx(delta)
