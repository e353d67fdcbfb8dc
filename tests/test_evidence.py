import numpy as np
import pytest
from scipy import integrate, special, stats

from swarmmap.maps import cells
from swarmmap.maps import evidence as ev
from swarmmap.grid import GridGeometry
from swarmmap.poselog import PoseLog


def _quad_cell(mu, cov, x0, x1, y0, y1):
    """High-precision reference: integrate the x-marginal times the conditional y-probability."""
    sx, sy = np.sqrt(cov[0, 0]), np.sqrt(cov[1, 1])
    r = cov[0, 1] / (sx * sy)
    s = np.sqrt(1 - r * r)

    def f(x):
        z = (x - mu[0]) / sx
        m = mu[1] + r * sy * z
        return stats.norm.pdf(z) / sx * (special.ndtr((y1 - m) / (sy * s)) - special.ndtr((y0 - m) / (sy * s)))

    lo, hi = max(x0, mu[0] - 12 * sx), min(x1, mu[0] + 12 * sx)
    if lo >= hi:
        return 0.0
    val, _ = integrate.quad(f, lo, hi, epsabs=1e-14, epsrel=1e-12, limit=200, points=[mu[0]] if lo < mu[0] < hi else None)
    return val


def _dense(mu, cov, grid):
    m = np.asarray(mu, float)[None]
    c = np.asarray(cov, float)[None]
    ny, nx = grid.shape
    return cells.cell_integrals(m, c, grid.origin_m[0], grid.origin_m[1], grid.cell_m[0], grid.cell_m[1], nx, ny, 8.0,
                             cells.GL_X, cells.GL_W, cells.GL_N)[0]


@pytest.mark.parametrize("sx, sy, r", [
    (0.05, 0.03, 0.0), (0.05, 0.03, 0.4), (0.04, 0.04, 0.8), (0.05, 0.02, 0.99), (0.03, 0.05, -0.99),
    (0.002, 0.003, 0.5), (0.003, 0.001, 0.0),   # sigma much smaller than a cell
    (0.6, 0.4, 0.3), (0.5, 0.5, -0.95),         # sigma much larger than a cell
])
def test_cell_integrals_match_quadrature(rng, sx, sy, r):
    grid = GridGeometry(origin_m=(0.0, 0.0), cell_m=(0.02, 0.02), shape=(50, 50))
    for _ in range(2):
        mu = rng.uniform(0.3, 0.7, 2)
        cov = np.array([[sx * sx, r * sx * sy], [r * sx * sy, sy * sy]])
        p = _dense(mu, cov, grid)
        iy, ix = np.unravel_index(np.argsort(p.ravel())[::-1][:6], p.shape)  # the heaviest cells
        edge_iy, edge_ix = rng.integers(0, 50, 6), rng.integers(0, 50, 6)  # and random ones
        for a, b in zip(np.concatenate([iy, edge_iy]), np.concatenate([ix, edge_ix])):
            ref = _quad_cell(mu, cov, b * 0.02, (b + 1) * 0.02, a * 0.02, (a + 1) * 0.02)
            assert abs(p[a, b] - ref) < 1e-7, (a, b, p[a, b], ref)


def test_cell_integrals_against_scipy_multivariate_normal(rng):
    grid = GridGeometry(origin_m=(0.0, 0.0), cell_m=(0.05, 0.05), shape=(10, 10))
    mu = np.array([0.27, 0.22])
    cov = np.array([[0.01, 0.006], [0.006, 0.008]])
    p = _dense(mu, cov, grid)
    mvn = stats.multivariate_normal(mu, cov)
    for a, b in [(4, 5), (3, 3), (6, 2), (0, 0)]:
        x0, x1, y0, y1 = b * 0.05, (b + 1) * 0.05, a * 0.05, (a + 1) * 0.05
        ref = mvn.cdf([x1, y1]) - mvn.cdf([x0, y1]) - mvn.cdf([x1, y0]) + mvn.cdf([x0, y0])
        assert p[a, b] == pytest.approx(ref, abs=2e-5)  # scipy's own accuracy is ~1e-5


def test_mass_is_one_when_the_grid_covers_the_window():
    grid = GridGeometry(origin_m=(0.0, 0.0), cell_m=(0.01, 0.013), shape=(150, 200))
    for r in (0.0, 0.7, -0.97):
        cov = np.array([[0.01 ** 2, r * 0.01 * 0.015], [r * 0.01 * 0.015, 0.015 ** 2]])
        assert _dense([1.0, 0.97], cov, grid).sum() == pytest.approx(1.0, abs=1e-9)


def test_bvnu_is_a_cdf(rng):
    for _ in range(200):
        h, k, r = rng.normal(0, 2), rng.normal(0, 2), rng.uniform(-0.999, 0.999)
        v = cells.bvnu(h, k, r, cells.GL_X, cells.GL_W, cells.GL_N)
        assert 0.0 <= v <= 1.0
        assert v <= min(special.ndtr(-h), special.ndtr(-k)) + 1e-15
    assert cells.bvnu(0.0, 0.0, 0.0, cells.GL_X, cells.GL_W, cells.GL_N) == pytest.approx(0.25, abs=1e-15)
    assert cells.bvnu(0.0, 0.0, 0.5, cells.GL_X, cells.GL_W, cells.GL_N) == pytest.approx(0.25 + np.arcsin(0.5) / (2 * np.pi), abs=1e-15)


def _log(means, sig, rho=0.0):
    n = len(means)
    return PoseLog.from_arrays(robot=np.zeros(n), t=np.arange(n, dtype=float), x=means[:, 0], y=means[:, 1],
                               cxx=np.full(n, sig ** 2), cxy=np.full(n, rho * sig ** 2), cyy=np.full(n, sig ** 2))


def test_scores(rng):
    grid = GridGeometry(origin_m=(0.0, 0.0), cell_m=(0.02, 0.02), shape=(50, 50))
    means = rng.uniform(0.2, 0.5, (300, 2))
    s = ev.free_probability(_log(means, 0.01), grid, score="sum", scale_c=4.0)
    assert s.p_free.max() == pytest.approx(1 - np.exp(-4.0))
    assert s.p_free.min() >= 0 and s.p_free[45:, 45:].max() < 1e-6
    m = ev.free_probability(_log(means, 0.01), grid, score="mean-above-rho", filter_size=1)
    covered = m.count > 0
    assert np.all(m.p_free[~covered] == 0)
    # eq. 6.3: p_f = 1 - exp(-mean log(1/(1-p))) is a mean in log space of the kept p, so it lies in [rho, max p]
    assert np.all(m.p_free[covered] > 0.05 - 1e-12) and m.p_free.max() < 1


def test_diagonal_and_correlated_paths_agree(rng):
    grid = GridGeometry(origin_m=(0.0, 0.0), cell_m=(0.02, 0.02), shape=(40, 40))
    means = rng.uniform(0.2, 0.6, (50, 2))
    a = ev.free_probability(_log(means, 0.03, 0.0), grid)
    b = ev.free_probability(_log(means, 0.03, 1e-9), grid)
    np.testing.assert_allclose(a.score, b.score, atol=1e-8)


def test_relative_score_is_eq_6_3_on_integrals_over_their_peak(rng):
    """mean-above-rho-relative equals eq. 6.3 evaluated on each sample's cell integrals divided by its
    largest one (the dense slow reference), diagonal and correlated samples alike."""
    grid = GridGeometry.covering((0.0, 0.0), (1.0, 1.0), 0.05)
    n = 40
    means = rng.uniform(0.2, 0.8, (n, 2))
    sx, sy = rng.uniform(0.05, 0.12, n), rng.uniform(0.05, 0.12, n)
    cxy = np.where(np.arange(n) % 2 == 0, 0.0, 0.5 * sx * sy)  # half the samples correlated
    log = PoseLog.from_arrays(robot=np.arange(n), t=np.zeros(n), x=means[:, 0], y=means[:, 1], cxx=sx ** 2,
                              cxy=cxy, cyy=sy ** 2)
    res = ev.free_probability(log, grid, score="mean-above-rho-relative", rho=0.05, filter_size=1)
    ny, nx = grid.shape
    p = cells.cell_integrals(np.ascontiguousarray(log.means), np.ascontiguousarray(log.covariances), 0.0, 0.0,
                                0.05, 0.05, nx, ny, 6.0, cells.GL_X, cells.GL_W, cells.GL_N)
    q = np.minimum(p / p.max(axis=(1, 2), keepdims=True), 1 - 1e-3)
    kept = q > 0.05
    s = np.where(kept, -np.log1p(-q), 0.0).sum(axis=0)
    c = kept.sum(axis=0)
    ref = np.where(c > 0, -np.expm1(-s / np.maximum(c, 1)), 0.0)
    np.testing.assert_allclose(res.p_free, ref, atol=1e-10)
    np.testing.assert_array_equal(res.count, c)


def test_visits_score_is_the_sum_of_integrals_and_ignores_sigma(rng):
    """``visits``: s is the sum of the dense cell integrals (the slow reference), and a uniform
    lattice of samples gives the same evidence in its sharp (sigma 0.01 m) and blurred (0.06 m)
    halves, where eq. 5.2's sum weighs the sharp half about 1.8 times as much."""
    grid = GridGeometry.covering((0.0, 0.0), (1.0, 1.0), 0.05)
    n = 30
    means = rng.uniform(0.2, 0.8, (n, 2))
    sig = rng.uniform(0.01, 0.03, n)  # 6 sigma inside the grid: the whole mass on it
    log = PoseLog.from_arrays(robot=np.arange(n), t=np.zeros(n), x=means[:, 0], y=means[:, 1], cxx=sig ** 2,
                              cxy=np.zeros(n), cyy=sig ** 2)
    ny, nx = grid.shape
    p = cells.cell_integrals(np.ascontiguousarray(log.means), np.ascontiguousarray(log.covariances), 0.0, 0.0,
                          0.05, 0.05, nx, ny, 6.0, cells.GL_X, cells.GL_W, cells.GL_N)
    res = ev.free_probability(log, grid, score="visits")
    np.testing.assert_allclose(res.score, p.sum(axis=0), rtol=1e-12, atol=1e-15)
    assert res.score.sum() == pytest.approx(n, rel=1e-6)  # every sample adds its own mass, 1
    # a lattice 0.01 m apart: sharp samples left of x = 2 m, blurred ones right of it
    side = np.arange(0.005, 4.0, 0.01)
    xx, yy = np.meshgrid(side, side[:100])
    sigma = np.where(xx < 2.0, 0.01, 0.06).ravel()
    lattice = PoseLog.from_arrays(robot=np.arange(xx.size), t=np.zeros(xx.size), x=xx.ravel(), y=yy.ravel(),
                                  cxx=sigma ** 2, cxy=np.zeros(xx.size), cyy=sigma ** 2)
    g = GridGeometry(origin_m=(0.0, 0.0), cell_m=(0.05, 0.05), shape=(20, 80))
    rows = slice(6, 14)  # away from the lattice's lower and upper edge
    sharp, blurred = (slice(8, 32), slice(48, 72))  # cells 0.4-1.6 m and 2.4-3.6 m
    for score, ratio in (("visits", (0.999, 1.001)), ("sum", (1.5, np.inf))):
        s = ev.free_probability(lattice, g, score=score).score
        r = s[rows, sharp].mean() / s[rows, blurred].mean()
        assert ratio[0] < r < ratio[1], (score, r)


def _random_log(rng, n, *, sigma_m=(0.01, 0.4), r_max=0.95, spread=(-0.1, 2.1)):
    sx, sy = np.exp(rng.uniform(np.log(sigma_m[0]), np.log(sigma_m[1]), (2, n)))
    r = rng.uniform(-r_max, r_max, n)
    x, y = rng.uniform(*spread, (2, n))
    return PoseLog.from_arrays(robot=np.zeros(n, int), t=np.arange(n, dtype=float), x=x, y=y, cxx=sx ** 2,
                               cxy=r * sx * sy, cyy=sy ** 2)


def _dense_scores(log, grid, rho, mode):
    """Eq. 6.3's sums from every sample's full 6-sigma window (no pruning): the reference of the
    pruned kernel."""
    ny, nx = grid.shape
    score, count = np.zeros((ny, nx)), np.zeros((ny, nx), int)
    P = cells.cell_integrals(np.ascontiguousarray(log.means), np.ascontiguousarray(log.covariances), grid.origin_m[0],
                          grid.origin_m[1], grid.cell_m[0], grid.cell_m[1], nx, ny, 6.0, cells.GL_X, cells.GL_W, cells.GL_N)
    for p in P:
        if mode == 2:
            p = np.minimum(p / max(p.max(), 1e-300), 1 - 1e-3)
        keep = p > rho
        score[keep] += -np.log1p(-p[keep])
        count += keep
    return score, count


@pytest.mark.parametrize("score, mode", [("mean-above-rho", 1), ("mean-above-rho-relative", 2)])
def test_pruned_windows_change_nothing(score, mode):
    """The rho-reach window cut (cells._reach) against full windows: the same sums and counts,
    on samples from a tenth of a cell to 20 cells, means on and beyond the grid's edge."""
    grid = GridGeometry(origin_m=(0.0, 0.0), cell_m=(0.05, 0.05), shape=(24, 30))
    log = _random_log(np.random.default_rng(5), 300, sigma_m=(0.005, 1.0), spread=(-0.2, 1.4))
    ref_s, ref_c = _dense_scores(log, grid, 0.05, mode)
    got = ev.free_probability(log, grid, score=score, method="exact")
    assert np.array_equal(got.count, ref_c)
    assert np.allclose(got.score, ref_s, rtol=1e-12, atol=1e-12)


def test_midpoint_rule_error_bound():
    """_midpoint_lattice within 2e-5 of each exact integral, relative, within 2.6 sigma of the mean
    whenever the smallest sigma spans at least FAST_CELLS cells (|r| < 0.9)."""
    rng = np.random.default_rng(9)
    dx = 0.02
    worst = 0.0
    for _ in range(40):
        lam = (cells.FAST_CELLS * dx * rng.uniform(1.0, 3.0)) ** 2
        ratio = rng.uniform(1.0, 4.0)
        a = rng.uniform(0, np.pi)
        rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        cov = rot @ np.diag([lam, lam * ratio]) @ rot.T
        if abs(cov[0, 1]) / np.sqrt(cov[0, 0] * cov[1, 1]) >= 0.9:
            continue
        grid = GridGeometry(origin_m=(0.0, 0.0), cell_m=(dx, dx), shape=(120, 120))
        mu = rng.uniform(1.1, 1.3, 2)
        exact = _dense(mu, cov, grid)
        F = np.empty(grid.shape[0] * grid.shape[1])
        cells._midpoint_lattice(mu[0], mu[1], cov[0, 0], cov[0, 1], cov[1, 1], np.linalg.det(cov), 0.0, 0.0, dx, dx,
                             0, 0, 120, 120, np.inf, F)
        approx = F.reshape(grid.shape)
        c = (np.stack(np.meshgrid(np.arange(120), np.arange(120)), -1) + 0.5) * dx - mu
        m2 = np.einsum("...i,ij,...j->...", c, np.linalg.inv(cov), c)
        near = m2 <= 2.6 ** 2
        worst = max(worst, float(np.max(np.abs(approx[near] / exact[near] - 1))))
    assert 1e-8 < worst <= 2e-5


@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize("score", ["mean-above-rho-relative", "mean-above-rho", "sum", "visits"])
def test_fast_path_within_1e3_of_exact(seed, score):
    """method='fast' against 'exact' on random logs (sigma half a cell to 20 cells, random
    correlations, means beyond the edge): p_f within 1e-3 and |P_i| the same."""
    grid = GridGeometry.covering((0, 0), (2, 2), 0.02)
    log = _random_log(np.random.default_rng(seed), 800)
    e, f = (ev.free_probability(log, grid, score=score, method=m) for m in ("exact", "fast"))
    assert np.abs(e.p_free - f.p_free).max() <= 1e-3
    assert np.array_equal(e.count, f.count)
    if score != "mean-above-rho":  # there a sample wider than 4 cells never holds rho of a cell
        assert not np.array_equal(e.score, f.score)  # the fast path was taken


@pytest.mark.parametrize("case", ["one wide sample", "far below a cell", "far above a cell", "on the edge",
                                  "beyond the edge"])
def test_fast_path_degenerate_cases(case):
    grid = GridGeometry.covering((0, 0), (2, 2), 0.02)
    s, r, x, y = {"one wide sample": (0.15, 0.5, 1.0, 1.0), "far below a cell": (0.001, 0.5, 1.0, 1.0),
                  "far above a cell": (1.5, -0.6, 1.0, 1.0), "on the edge": (0.12, 0.3, 0.0, 2.0),
                  "beyond the edge": (0.12, 0.3, 2.05, 1.0)}[case]
    log = PoseLog.from_arrays(robot=[0], t=[0.0], x=[x], y=[y], cxx=[s * s], cxy=[r * s * 0.8 * s], cyy=[0.64 * s * s])
    for score in ("mean-above-rho-relative", "mean-above-rho", "sum"):
        e, f = (ev.free_probability(log, grid, score=score, method=m) for m in ("exact", "fast"))
        assert np.abs(e.p_free - f.p_free).max() <= 1e-3, score
        assert np.array_equal(e.count, f.count), score


def test_unknown_evidence_method_is_refused():
    from swarmmap.errors import ParameterError

    log = PoseLog.from_arrays(robot=[0], t=[0.0], x=[1.0], y=[1.0], cxx=[0.01], cxy=[0.0], cyy=[0.01])
    with pytest.raises(ParameterError, match="evidence"):
        ev.free_probability(log, GridGeometry.covering((0, 0), (2, 2), 0.02), method="quick")
