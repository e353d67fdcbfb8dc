import numpy as np
import pytest

from swarmmap.maps import topology as tp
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


def _blurred_obstacles(rng, minima):
    """A 120 x 120 p_f map: free space near 1 with noise, and discs whose p_f dips to ``minima`` (not 0),
    blurred as drifting estimates blur them."""
    from scipy import ndimage

    yy, xx = np.mgrid[0:120, 0:120]
    p = np.ones((120, 120))
    centres = [(30, 30), (30, 90), (90, 30), (90, 90), (60, 60)]
    for (cy, cx), m in zip(centres, minima):
        inside = (yy - cy) ** 2 + (xx - cx) ** 2 <= 9 ** 2
        p[inside] = m
    p = ndimage.gaussian_filter(p, 2.0)
    return np.clip(p - 0.12 * ndimage.gaussian_filter(rng.random(p.shape), 1.0), 0.0, 1.0)


def test_default_rule_counts_obstacles_that_never_reach_zero(rng):
    """Obstacles with p_f minima 0.15-0.3: every one counted (their bars die at 0.7-0.85, before the
    range's end, so the thesis's arrows miss them)."""
    
    minima = [0.15, 0.2, 0.25, 0.3, 0.18]
    p = _blurred_obstacles(rng, minima)
    pers = tp.grid_persistence(p)
    count = tp.count_features(pers)
    assert (count.betti0, count.betti1) == (1, 5) and count.margin > 0.2
    assert pers.betti(1) <= 1  # the thesis's rule: at most the deepest is an arrow
    from swarmmap.maps import segment

    seg = segment.segment_obstacles(p, count.alpha_opt)
    assert seg.obstacles == 5  # the count's threshold segments all of them


def test_counting_rules_on_pure_noise(rng):
    """Free space with p_f dips up to 0.3 deep and no obstacle: the default rule counts nothing; the
    gap rule, which always counts a bar, counts a spurious one."""
    from scipy import ndimage

    
    p = 1.0 - 0.3 * ndimage.gaussian_filter(rng.random((120, 120)), 1.5)
    p = 1.0 - 0.3 * (1.0 - p - (1.0 - p).min()) / np.ptp(1.0 - p)  # dips span exactly [0, 0.3]
    pers = tp.grid_persistence(p)
    assert len(pers.bars(1)) > 20  # plenty of noise holes
    assert tp.count_features(pers).betti1 == 0 and tp.count_features(pers, rule="arrows").betti1 == 0
    assert tp.count_features(pers, rule="gap").betti1 >= 1


def test_count_threshold_keeps_counted_holes_open():
    """delta_opt is the largest death of an uncounted bar, but never reaches a counted bar's death."""
    
    pers = tp.Persistence({0: np.array([[0.1, np.inf]]), 1: np.array([[0.2, 0.7], [0.15, 0.3], [0.45, 0.75]])}, (0.1, 0.9))
    c = tp.count_features(pers, min_persistence=0.35)
    assert c.counted[1].tolist() == [True, False, False] and c.betti1 == 1
    assert c.delta_opt < 0.7 and c.delta_opt == pytest.approx(0.7)  # 0.75's bar is uncounted but dies later
    assert c.margin == pytest.approx(0.5 - 0.3)
    arrows = tp.count_features(pers, rule="arrows")
    assert arrows.betti1 == 0 and arrows.delta_opt == pers.delta_opt == 0.75


def test_noise_persistence_is_a_significance_level(rng):
    """On exponential noise the longest bar exceeds the level in about `significance` of the maps,
    and a few long real bars do not move the level."""
    n, beta = 400, 0.05
    exceeded = 0
    for _ in range(400):
        noise = rng.exponential(beta, n)
        level = tp.noise_persistence(noise, significance=0.05)
        exceeded += noise.max() > level
        with_features = tp.noise_persistence(np.concatenate([noise, [0.6, 0.7, 0.8]]), significance=0.05)
        assert abs(with_features - level) < 0.2 * level and with_features < 0.6
    assert 0.01 < exceeded / 400 < 0.11  # 0.05 expected
    assert tp.noise_persistence(rng.exponential(beta, 20)) == 0.0  # too few bars: no estimate


def test_an_arrow_born_at_the_ranges_end_is_not_counted(rng):
    """A free speck (p_f 0.105) in unexplored ground (p_f 0) is a component alive at the range's end
    (0.9) but born 0.005 before it, shorter than most noise bars: the default rule does not count it,
    the thesis's arrows do."""
    from scipy import ndimage

    noise = ndimage.gaussian_filter(rng.random((120, 120)), 1.0)
    p = 0.6 + 0.3 * (noise - noise.min()) / np.ptp(noise)  # free space with plenty of noise bars
    yy, xx = np.mgrid[:120, :120]
    for cy, cx in [(30, 30), (30, 90), (90, 30), (90, 90), (60, 60)]:
        p[(yy - cy) ** 2 + (xx - cx) ** 2 <= 81] = 0.0
    p[:12, :12] = 0.0  # unexplored corner
    p[5, 5] = 0.105
    pers = tp.grid_persistence(p)
    assert len(pers.bars(0)) >= tp.NOISE_MIN_BARS
    assert tp.count_features(pers, rule="arrows").betti0 == 2
    count = tp.count_features(pers)
    assert (count.betti0, count.betti1) == (1, 5)
    assert tp.arrow_floor(tp.bar_persistence(pers, 0)) > 0.005


def test_steepest_extent_finds_a_blurred_edge():
    """A disc obstacle blurred over 4 cells, with alpha_opt at its foot (0.1): the level through the
    steepest slope is the half-way level 0.5, and the grown obstacle's area is the disc's."""
    from scipy import ndimage

    from swarmmap.maps import segment

    yy, xx = np.mgrid[:160, :160]
    disc = (yy - 80) ** 2 + (xx - 80) ** 2 <= 30 ** 2
    p = ndimage.gaussian_filter(np.where(disc, 0.0, 1.0), 4.0)
    level = segment.steepest_extent(p, 0.1, 0.9, levels=32)
    assert level == pytest.approx(0.5, abs=0.08)  # the boundary cells lie within a cell below the level
    thin = np.count_nonzero(segment.segment_obstacles(p, 0.1).labels)
    grown = np.count_nonzero(segment.segment_obstacles(p, 0.1, extent=level).labels)
    assert thin < 0.85 * disc.sum() and grown == pytest.approx(disc.sum(), rel=0.03)


def test_hysteresis_keeps_only_obstacles_that_reach_below_the_threshold():
    from swarmmap.maps import segment

    p = np.ones((40, 40))
    p[5:15, 5:15] = 0.05  # an obstacle
    p[15:18, 5:15] = 0.3  # its faded edge
    p[25:30, 25:30] = 0.3  # a noise blob that never reaches the threshold
    seg = segment.segment_obstacles(p, 0.1, extent=0.4)
    assert seg.n == 1 and np.count_nonzero(seg.labels) == 130
    assert segment.segment_obstacles(p, 0.4).n == 2


def _gudhi_pairs(values, construction):
    import gudhi

    cc = (gudhi.CubicalComplex(vertices=values) if construction == "V"
          else gudhi.CubicalComplex(top_dimensional_cells=values))
    cc.compute_persistence(homology_coeff_field=2, min_persistence=0.0)
    return {d: cc.persistence_intervals_in_dimension(d) for d in (0, 1)}


def _same_diagram(a, b):
    key = lambda p: sorted(map(tuple, np.round(np.asarray(p, float).reshape(-1, 2), 12)))  # noqa: E731
    return all(key(a[d]) == key(b[d]) for d in (0, 1))


def _test_grids(rng):
    """Random grids, smoothed ones, grids with many ties, degenerate shapes, and the p_f-like
    rasters of the thesis domains."""
    from scipy import ndimage

    from swarmmap import domains as dm
    from swarmmap.grid import GridGeometry

    grids = [rng.random((30, 41)), ndimage.gaussian_filter(rng.random((64, 64)), 2.0),
             np.round(ndimage.gaussian_filter(rng.random((50, 40)), 1.0), 2),
             rng.integers(0, 3, (37, 23)).astype(float), np.zeros((5, 7)),
             rng.random((1, 9)), rng.random((2, 9)), rng.random((9, 2)), rng.integers(0, 2, (3, 3)).astype(float)]
    for name in ("one-obstacle", "two-obstacles", "three-obstacles", "four-obstacles"):
        d = dm.builtin(name)
        occ = d.rasterize(GridGeometry.covering(d.origin_m, d.size_m, 0.04)).astype(float)
        grids.append(ndimage.gaussian_filter(occ, 1.5) + 0.01 * rng.random(occ.shape))
    return grids


@pytest.mark.parametrize("construction", ["T", "V"])
def test_cubical_pairs_are_gudhis_general_diagrams(construction):
    """The fast path (and, for V, the duality) against GUDHI's general cubical complex."""
    from swarmmap.maps.topology import cubical_pairs

    for g in _test_grids(np.random.default_rng(11)):
        assert _same_diagram(cubical_pairs(g, construction=construction), _gudhi_pairs(g, construction))


def test_fast_path_is_gudhis_public_door():
    """The compiled fast path called directly gives the pairs of GUDHI's public CubicalPersistence."""
    from swarmmap.maps.topology import _top_cell_pairs

    for g in _test_grids(np.random.default_rng(13)):
        g = np.ascontiguousarray(g)
        assert _same_diagram(dict(enumerate(_top_cell_pairs(g))), dict(enumerate(_top_cell_pairs(g, public=True))))


@pytest.mark.parametrize("construction", ["T", "V"])
def test_cubical_pairs_are_cubicalripsers(construction):
    """The pairs of the implementation before GUDHI's fast path (CubicalRipser), on random grids
    with ties. Grids one cell thin are left out: CubicalRipser's V-construction reads every
    vertex of a 1 x n grid as its own essential component (GUDHI's general complex, above, and
    the fast path find one)."""
    cripser = pytest.importorskip("cripser" if construction == "V" else "tcripser")
    from swarmmap.maps.topology import cubical_pairs

    for g in _test_grids(np.random.default_rng(12)):
        if min(g.shape) == 1:
            continue
        r = cripser.computePH(np.ascontiguousarray(g), maxdim=1)
        ref = {d: r[r[:, 0] == d][:, 1:3].copy() for d in (0, 1)}
        for d in (0, 1):
            ref[d][ref[d][:, 1] > 1e300, 1] = np.inf
            ref[d] = ref[d][ref[d][:, 1] > ref[d][:, 0]]  # CubicalRipser keeps zero-length pairs
        assert _same_diagram(cubical_pairs(g, construction=construction), ref)
