"""The chapter-4 point-cloud barcodes (swarmmap.maps.cloud): the thesis's Rips path and the p_f-filtered
triangulation of landmarks, on maps with known holes, outliers inside them and close calls."""
import numpy as np
import pytest

from swarmmap.grid import GridGeometry
from swarmmap.maps import cloud, segment
from swarmmap.maps import topology as tp


def _grid(occ):
    """p_f = 1 on free cells, 0 on obstacles."""
    return np.where(occ, 0.0, 1.0)


@pytest.mark.parametrize("complex_", ["rips", "alpha"])
def test_rips_counts_the_hole(complex_):
    grid = GridGeometry.covering((0, 0), (2.0, 2.0), 0.02)
    occ = np.zeros((100, 100), bool)
    occ[35:65, 35:65] = True  # a 0.6 m square: larger than 3 Delta
    pers, marks, delta = cloud.rips_persistence(_grid(occ), grid, samples=8000, landmarks=400, complex_=complex_, rng=3)
    assert (pers.betti(0), pers.betti(1)) == (1, 1)
    assert len(marks) == 400 and 0 < delta < 0.2


def test_maxmin_landmarks_cover(rng):
    pts = rng.random((2000, 2))
    marks, delta = cloud.maxmin_landmarks(pts, 100, rng=0)
    d = np.min(np.linalg.norm(pts[:, None] - marks[None], axis=2), axis=1)
    assert d.max() == pytest.approx(delta)


def _noisy_annulus(rng, r_in, r_out, n=100, cell=0.02):
    """A p_f map of a 2 m square: free in the annulus r_in < r < r_out m about the centre (p_f 0.9
    with noise of std 0.05), no evidence (p_f 0) inside and outside it."""
    c = (np.arange(n) + 0.5) * cell - 1.0
    r = np.hypot(*np.meshgrid(c, c))
    free = (r > r_in) & (r < r_out)
    return np.where(free, np.clip(0.9 + 0.05 * rng.standard_normal((n, n)), 0.0, 1.0), 0.0)


@pytest.mark.parametrize("r_in, r_out", [(0.2, 0.6), (0.3, 0.9), (0.12, 0.5)])
def test_weighted_barcode_counts_the_hole_of_noisy_annuli(rng, r_in, r_out):
    grid = GridGeometry.covering((0, 0), (2.0, 2.0), 0.02)
    pers, marks, delta = cloud.weighted_persistence(_noisy_annulus(rng, r_in, r_out), grid, landmarks=800, rng=rng)
    c = tp.count_features(pers)
    assert (c.betti0, c.betti1) == (1, 1)  # the ring, and the disc it holds
    assert pers.range_ == (0.1, 0.9) and len(marks) == 800 and 0 < delta < 0.1


def test_evidence_inside_a_hole_is_ignored(rng):
    """Drifting estimates put samples inside obstacles: evidence fading into two squares from all
    their sides (p_f 0.7 at the edge, e-folding over 0.05 m) leaves each one hole, counted with a
    wide margin, and the grid filtration of the same map agrees."""
    from scipy import ndimage

    grid = GridGeometry.covering((0, 0), (2.0, 2.0), 0.02)
    occ = np.zeros((100, 100), bool)
    occ[25:50, 25:50] = True
    occ[60:80, 55:85] = True
    depth = ndimage.distance_transform_edt(occ) * 0.02  # m into an obstacle
    p = np.where(occ, 0.7 * np.exp(-(depth - 0.02) / 0.05), 1.0)
    pers, _, _ = cloud.weighted_persistence(p, grid, rng=rng)
    c, g = tp.count_features(pers), tp.count_features(tp.grid_persistence(p))
    assert (c.betti0, c.betti1) == (g.betti0, g.betti1) == (1, 2)
    assert c.margin > 0.5


def _checks(p, grid, rng, landmarks=1000):
    pers, _, delta = cloud.weighted_persistence(p, grid, landmarks=landmarks, rng=rng)
    c = tp.count_features(pers)
    g = tp.count_features(tp.grid_persistence(p))
    seg = segment.segment_obstacles(p, g.alpha_opt)
    return c, cloud.cloud_checks(c, pers, delta, grid_count=g, segmentation=seg, grid=grid)


def test_a_clear_count_has_no_warning_and_a_close_call_has_one(rng):
    grid = GridGeometry.covering((0, 0), (2.0, 2.0), 0.02)
    occ = np.zeros((100, 100), bool)
    occ[30:60, 30:60] = True
    c, warnings = _checks(_grid(occ), grid, rng)
    assert c.betti1 == 1 and c.margin == pytest.approx(0.8) and warnings == []
    # beside a clear obstacle, one whose bar persists over 0.37 (counted: at least 0.35) and a
    # patch whose bar persists over 0.31 (not counted): a margin of 0.06, a close call
    p = np.full((100, 100), 0.9)
    p[10:30, 10:30] = 0.0
    p[60:80, 10:30] = 0.9 - 0.37
    p[60:80, 60:80] = 0.9 - 0.31
    c, warnings = _checks(p, grid, rng)
    assert c.betti1 == 2 and c.margin == pytest.approx(0.06)
    assert any("close call" in w and "margin 0.06" in w for w in warnings)


def test_obstacles_thinner_than_the_landmark_spacing_are_flagged(rng):
    grid = GridGeometry.covering((0, 0), (2.0, 2.0), 0.02)
    occ = np.zeros((100, 100), bool)
    occ[40:60, 49:51] = True  # a wall 0.04 m thick
    _, warnings = _checks(_grid(occ), grid, rng, landmarks=100)  # landmarks about 0.2 m apart
    assert any("0.04 m thick" in w and "rips_landmarks" in w for w in warnings)


def _alpha_opt_count(p, grid, rng):
    """The default construction as make_maps runs it: Algorithm 1 at the grid barcode's alpha_opt."""
    alpha = tp.count_features(tp.grid_persistence(p)).alpha_opt
    pers, _, _ = cloud.rips_persistence(p, grid, threshold=alpha, rng=rng)
    return tp.count_features(pers, rule="arrows")


@pytest.mark.parametrize("r_in, r_out", [(0.2, 0.6), (0.3, 0.9)])
def test_alpha_opt_counts_the_hole_of_noisy_annuli(rng, r_in, r_out):
    grid = GridGeometry.covering((0, 0), (2.0, 2.0), 0.02)
    c = _alpha_opt_count(_noisy_annulus(rng, r_in, r_out), grid, rng)
    assert (c.betti0, c.betti1) == (1, 1)


def test_alpha_opt_ignores_samples_inside_an_obstacle_that_fill_the_thesis_cloud(rng):
    """Drifting estimates put samples inside a 0.5 m square (p_f 0.35 there): Algorithm 1 at the
    thesis's fixed 0.2 keeps them and its cloud fills the hole; at alpha_opt the cloud leaves them
    out and the hole is counted."""
    grid = GridGeometry.covering((0, 0), (2.0, 2.0), 0.02)
    occ = np.zeros((100, 100), bool)
    occ[25:50, 25:50] = True
    p = np.where(occ, 0.35, 1.0)
    thesis, _, _ = cloud.rips_persistence(p, grid, threshold=0.2, rng=rng)
    assert thesis.betti(1) == 0
    c = _alpha_opt_count(p, grid, rng)
    assert (c.betti0, c.betti1) == (1, 1) and c.margin > 0.0
