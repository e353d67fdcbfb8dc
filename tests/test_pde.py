import itertools
import json
import pickle

import numba
import numpy as np
import pytest
from scipy.special import ndtr

from swarmmap.pde._tuning import SpacingTuner
from swarmmap.pde import (ADRModel, Deployment, indicator_map, invert, iou, noise_objective, perimeter,
                          simulate_encounters, square_grid, tube_initial_guess)
from swarmmap.pde.indicator import INDICATOR_LEVELS
from swarmmap.pde.invert import tube_end_time


def _model(n, deps, *, T=20.0, D=5e-4, k=1.0, **kw):
    return ADRModel(square_grid(n), deps, diffusion_m2_per_s=D, rate_per_s=k, duration_s=T, **kw)


@pytest.mark.parametrize("v", [(0.0, 0.0), (0.012, 0.0), (-0.01, 0.007), (0.05, -0.05)])
def test_mass_is_conserved_without_reaction(v):
    m = _model(31, [Deployment((0.2, 0.8), v, 0.05)], T=60.0)
    G, states = m.forward(np.zeros((31, 31)), 0, keep=True)
    np.testing.assert_allclose(G, 1.0, atol=1e-12)
    assert states.min() >= -1e-15  # the step keeps masses non-negative


def _exact_masses(n, centre, sigma):
    e = np.arange(n + 1) / n
    return np.outer(np.diff(ndtr((e - centre[1]) / sigma)), np.diff(ndtr((e - centre[0]) / sigma)))


def test_converges_to_the_free_space_gaussian():
    v, D, T, s0, x0 = (0.012, 0.006), 5e-4, 10.0, 0.05, (0.35, 0.4)
    errors = []
    for n in (25, 50, 100):
        m = _model(n, [Deployment(x0, v, s0)], T=T, D=D)
        G, states = m.forward(np.zeros((n, n)), 0, keep=True)
        exact = _exact_masses(n, (x0[0] + v[0] * T, x0[1] + v[1] * T), np.sqrt(s0 ** 2 + 2 * D * T))
        errors.append(np.abs(states[-1].reshape(n, n) - exact).sum())
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert errors[-1] < 0.02 and np.all(orders > 0.9), (errors, orders)


def test_taylor_remainder_falls_at_rate_two(rng):
    truth = np.zeros((21, 21))
    truth[8:13, 8:13] = 1.0
    deps = []
    for start, vel in (((0.15, 0.5), (0.012, 0.0)), ((0.5, 0.15), (0.0, 0.012))):
        d = Deployment(start, vel, 0.05)
        m = _model(21, [d], T=40.0)
        G, _ = m.forward(truth, 0)
        deps.append(Deployment(start, vel, 0.05, m.times, G + 0.01 * np.sin(m.times)))
    model = _model(21, deps, T=40.0)
    K = rng.uniform(0.2, 0.8, (21, 21))
    dK = rng.normal(size=(21, 21))
    J, g = model.objective_and_gradient(K, regularization=1e-3)
    hs = np.array([1e-1, 1e-2, 1e-3])
    rem = [abs(model.objective_and_gradient(K + h * dK, regularization=1e-3)[0] - J - h * float(g @ dK.ravel())) for h in hs]
    rates = np.log10(np.array(rem[:-1]) / np.array(rem[1:]))
    assert np.all(np.abs(rates - 2.0) < 0.2), rates


def test_micro_ensemble_matches_the_macro_density():
    n_rob, T = 40_000, 20.0
    start, v, s0 = (0.3, 0.45), (0.012, 0.004), 0.05
    t, g, _, pos = simulate_encounters(np.zeros((10, 10), bool), start_m=start, velocity_mps=v, sigma0_m=s0,
                                       robots=n_rob, diffusion_m2_per_s=5e-4, duration_s=T, dt_s=0.05, rng=7, keep_positions=True)
    assert g[-1] == 1.0
    m = _model(50, [Deployment(start, v, s0)], T=T)
    _, states = m.forward(np.zeros((50, 50)), 0, keep=True)
    macro = states[-1].reshape(10, 5, 10, 5).sum(axis=(1, 3))  # 10 x 10 bins
    hist = np.histogram2d(pos[:, 1], pos[:, 0], bins=10, range=[[0, 1], [0, 1]])[0] / n_rob
    sd = np.sqrt(macro * (1 - macro) / n_rob)
    assert np.all(np.abs(hist - macro) <= 4.5 * sd + 2e-3)
    np.testing.assert_allclose(pos.mean(axis=0), np.array(start) + np.array(v) * T, atol=3e-3)


def test_micro_robots_stop_at_the_feature():
    feature = np.zeros((26, 26), bool)
    feature[10:16, 12:16] = True
    t, g, stopped = simulate_encounters(feature, start_m=(0.1, 0.5), velocity_mps=(0.012, 0.0), sigma0_m=0.05,
                                        robots=500, diffusion_m2_per_s=5e-4, duration_s=80.0, dt_s=1.0, rng=1)
    assert g[0] == 1.0 and np.all(np.diff(g) <= 0) and g[-1] < 0.9
    assert np.isclose(1 - g[-1], np.isfinite(stopped).mean())


def test_robots_sense_the_exact_feature_or_within_range():
    from swarmmap.domains.sources import build_domain
    from swarmmap.pde.config import PdeConfig
    from swarmmap.pde.experiment import feature_sensor
    from swarmmap.scenario import load_any_scenario

    domain = build_domain(load_any_scenario("adr-triangle").domain)  # vertices (0.3, 0.3), (0.7, 0.3), (0.5, 0.7)
    p = np.array([[0.5, 0.31], [0.5, 0.29], [0.5, 0.27], [0.3005, 0.3005], [0.5, 0.69], [0.5, 0.715], [0.1, 0.1]])
    exact = feature_sensor(domain, PdeConfig())(p)
    assert exact.tolist() == [True, False, False, True, True, False, False]
    near = feature_sensor(domain, PdeConfig(sensing_range_m=0.02))(p)
    assert near.tolist() == [True, True, False, True, True, True, False]
    # the thesis's 26 x 26 raster: (0.5, 0.31) and (0.5, 0.29) fall in cells centred at (0.519, 0.327), inside,
    # and (0.519, 0.288), outside
    coarse = feature_sensor(domain, PdeConfig(sensing="micro-grid"))(p)
    assert coarse[1] == False and coarse[0] == True  # noqa: E712


def test_micro_accepts_a_sensing_function():
    kw = dict(start_m=(0.1, 0.5), velocity_mps=(0.012, 0.0), sigma0_m=0.05, robots=400, diffusion_m2_per_s=5e-4,
              duration_s=80.0, dt_s=1.0, rng=2)
    _, g, _ = simulate_encounters(lambda p: np.zeros(len(p), bool), **kw)
    assert np.all(g == 1.0)
    _, g, stopped = simulate_encounters(lambda p: np.ones(len(p), bool), **kw)
    assert g[1] == 0.0 and np.all(stopped == 1.0)
    _, g, stopped = simulate_encounters(lambda p: np.hypot(p[:, 0] - 0.5, p[:, 1] - 0.5) <= 0.1, **kw)
    assert 1.0 < stopped.min() < 25.0 and g[-1] < 0.5  # the disc's edge is 0.3 m = 25 s ahead


def test_tube_ends_when_the_losses_end():
    d = [Deployment((0.1, 0.5), (0.01, 0.0), 0.05)]
    m = _model(20, d, T=40.0)
    times = m.times
    # loses 40 % of the robots at a constant rate in [10, 20] s
    g = np.where(times < 10.0, 1.0, np.where(times < 20.0, 1.0 - 0.04 * (times - 10.0), 0.6))
    m.g[0] = g
    assert abs(tube_end_time(m, 0, loss_quantile=0.99) - 19.9) < 2 * m.dt
    assert abs(tube_end_time(m, 0, loss_quantile=0.5) - 15.0) < 2 * m.dt
    assert tube_end_time(m, 0, loss_quantile=1.0) == 40.0
    short = tube_initial_guess(m.grid, m, [0], delta_m=0.1, until_s={0: 20.0})  # x from 0.1 to 0.3 m
    full = tube_initial_guess(m.grid, m, [0], delta_m=0.1)
    assert short[10, 7] == 1 and short[10, 10] == 0 and full[10, 10] == 1


def test_tube_guess_and_iou():
    d = [Deployment((0.1, 0.5), (0.01, 0.0), 0.05)]
    m = _model(20, d, T=40.0)
    K = tube_initial_guess(m.grid, m, [0], delta_m=0.15)
    assert K[10, 11] == 1 and K[10, 2] == 0 and K[0, 0] == 0 and K[10, 18] == 0  # line x = 0.1 to 0.5, start excluded
    assert tube_initial_guess(m.grid, m, [0], delta_m=0.15, exclude_starts=False)[10, 2] == 1
    assert iou(K, K) == 1.0 and iou(np.zeros_like(K), K) == 0.0


def _square_data_model(robots=None):
    """Three deployments whose g is the macro model's own answer for a 5 x 5 cell square."""
    truth = np.zeros((21, 21))
    truth[8:13, 9:14] = 1.0
    deps = []
    for start, vel in (((0.15, 0.5), (0.012, 0.0)), ((0.5, 0.15), (0.0, 0.012)), ((0.85, 0.5), (-0.012, 0.0))):
        m = _model(21, [Deployment(start, vel, 0.05)], T=60.0)
        G, _ = m.forward(truth, 0)
        deps.append(Deployment(start, vel, 0.05, m.times, G, robots=robots))
    return _model(21, deps, T=60.0)


def test_inversion_decreases_the_objective():
    model = _square_data_model()
    for method in ("l-bfgs-b", "projected-gradient"):
        inv = invert(model, method=method, max_iter=30, regularization=1e-3)
        assert inv.history[-1] < 0.2 * inv.history[0] and inv.pde_solves > 0 and inv.iterations <= 30
        assert 0.0 <= inv.K.min() and inv.K.max() <= 1.0
        assert np.all(np.diff(inv.history) <= 0.0)  # both are descent methods


def test_lbfgs_first_step_sets_the_pace():
    """The scaled first step is what makes L-BFGS-B fast here (measured: J / J0 = 0.0125 after 30
    iterations and 264 PDE solves; 0.31 with lbfgs_first_step = 0.01; projected gradient 0.020, 378)."""
    model = _square_data_model()
    fast = invert(model, max_iter=30, regularization=1e-3)
    slow = invert(model, max_iter=30, regularization=1e-3, lbfgs_first_step=0.01)
    pg = invert(model, method="projected-gradient", max_iter=30, regularization=1e-3)
    assert fast.history[-1] < 0.02 * fast.history[0]
    assert slow.history[-1] > 0.2 * slow.history[0]
    assert fast.history[-1] < pg.history[-1] and fast.pde_solves < pg.pde_solves


def test_several_starts_keep_the_lowest_objective():
    model = _square_data_model()
    both = invert(model, max_iter=15, regularization=1e-3, starts=("tube", "empty"))
    single = {s: invert(model, max_iter=15, regularization=1e-3, starts=(s,)) for s in ("tube", "empty")}
    assert both.objective_by_start == {s: inv.history[-1] for s, inv in single.items()}
    winner = min(single, key=lambda s: single[s].history[-1])
    assert both.start == winner and np.array_equal(both.K, single[winner].K)
    assert np.array_equal(both.history, single[winner].history)
    assert both.pde_solves == sum(inv.pde_solves for inv in single.values())
    again = invert(model, max_iter=15, regularization=1e-3, starts=[both.K])  # an array start continues from it
    assert again.start == "array 0" and again.history[0] == both.history[-1] >= again.history[-1]
    with pytest.raises(ValueError, match="starts\\[1\\] = 'zero'"):
        invert(model, starts=("tube", "zero"))


def test_noise_objective_is_the_expected_misfit_of_the_exact_model():
    """Robots stopping independently with survival p(t) (the macro model's answer): the misfit J of
    the exact p on their g averages delta^2 (closed form: the time integral of p (1 - p) / N / 2)."""
    model = _square_data_model(robots=400)
    p = model.g[0]
    assert noise_objective(model, [0]) == pytest.approx(0.5 * model.dt * np.sum(p * (1 - p)) / 400, rel=1e-12)
    rng = np.random.default_rng(7)
    u = rng.random((300, 400))  # 300 data sets of 400 robots: robot j stops when p falls below u_j
    stop = np.searchsorted(-p, -u)  # first step with p < u (p is non-increasing)
    g = (stop[:, :, None] > np.arange(p.size)).mean(axis=1)
    misfit = 0.5 * model.dt * np.sum((g - p) ** 2, axis=1)
    assert misfit.mean() == pytest.approx(noise_objective(model, [0]), rel=0.1)
    with pytest.raises(ValueError, match=r"model.deps\[0\].robots"):
        noise_objective(_square_data_model(), [0])


@pytest.mark.parametrize("method", ["l-bfgs-b", "projected-gradient"])
def test_discrepancy_stops_at_the_noise_level(method):
    model = _square_data_model(robots=100)  # delta^2 = 0.164; J <= 2 delta^2 after 14 (L-BFGS-B), 6 iterations
    noise = noise_objective(model, range(3))
    full = invert(model, method=method, max_iter=30, regularization=1e-3, starts=("tube",))
    stopped = invert(model, method=method, max_iter=30, regularization=1e-3, starts=("tube", "empty"), discrepancy=2.0)
    n = len(stopped.history)
    assert stopped.noise_objective == noise and full.noise_objective is None
    assert stopped.history[-1] <= 2.0 * noise < stopped.history[-2] and n < len(full.history)
    np.testing.assert_array_equal(stopped.history, full.history[:n])  # the same run, cut short
    assert stopped.start == "tube" and set(stopped.objective_by_start) == {"tube"}  # the empty start is not run
    assert model.objective(stopped.K, regularization=1e-3) == pytest.approx(stopped.history[-1], rel=1e-12)
    # the tube cannot get to 4 delta^2 in 3 iterations: the empty start then runs to convergence
    late = invert(model, method=method, max_iter=3, regularization=1e-3, starts=("tube", "empty"), discrepancy=4.0)
    empty = invert(model, method=method, max_iter=3, regularization=1e-3, starts=("empty",))
    assert late.objective_by_start["tube"] > 4.0 * noise and len(empty.history) == 4
    assert late.objective_by_start["empty"] == empty.history[-1]
    assert late.history[-1] == min(late.objective_by_start.values())


def test_indicator_map_picks_the_level_that_fits_the_data():
    model = _square_data_model()
    truth = np.zeros((21, 21))
    truth[8:13, 9:14] = 1.0
    assert model.objective(truth, regularization=1e-3) == model.objective_and_gradient(truth, regularization=1e-3)[0]
    # a soft patch below 0.5 everywhere in the right place, with a fainter halo: the 0.5 threshold finds nothing
    soft = 0.4 * truth
    soft[7, 9:14] = soft[13, 9:14] = 0.1
    ind = indicator_map(model, soft, [0, 1, 2], regularization=0.0)
    assert iou(soft, truth) == 0.0 and np.array_equal(ind.K, truth)
    assert 0.1 < ind.threshold <= 0.4 and ind.objective < 1e-20  # the data are the square's own
    assert ind.objective == min(ind.objective_by_threshold.values())
    assert ind.objective_by_threshold[0.1] > 1e-6 and ind.objective_by_threshold[0.45] > 1e-3  # halo; nothing


@pytest.mark.parametrize("angle_deg", [0.0, 30.0, 45.0])
def test_perimeter_matches_the_closed_form(angle_deg):
    """A square of side 0.4 m turned by angle_deg and a disc of radius 0.2 m: cell edges give the L1
    length, twice the width plus the height of the cells' bounding box (convex shapes); Crofton's
    estimate is the true length within 6 % at any angle."""
    n, h = 200, 1.0 / 200
    c = (np.arange(n) + 0.5) * h - 0.5
    x, y = np.meshgrid(c, c)
    a = np.deg2rad(angle_deg)
    u, v = x * np.cos(a) + y * np.sin(a), -x * np.sin(a) + y * np.cos(a)
    square, disc = (np.abs(u) <= 0.2) & (np.abs(v) <= 0.2), x ** 2 + y ** 2 <= 0.04
    for shape, l1 in ((square, 1.6 * (np.cos(a) + np.sin(a))), (disc, 1.6)):
        rows, cols = np.flatnonzero(shape.any(axis=1)), np.flatnonzero(shape.any(axis=0))
        box = 2 * h * (rows[-1] - rows[0] + 1 + cols[-1] - cols[0] + 1)  # of the cells
        assert perimeter(shape, h=h) == pytest.approx(box, abs=1e-9) == pytest.approx(l1, abs=8 * h)
    assert perimeter(square, h=h, metric="crofton") == pytest.approx(1.6, rel=0.06)
    assert perimeter(disc, h=h, metric="crofton") == pytest.approx(0.4 * np.pi, rel=0.06)
    for metric in ("axis", "crofton"):  # the walls are not boundary
        assert perimeter(np.ones((n, n), bool), h=h, metric=metric) == perimeter(np.zeros((n, n), bool), h=h) == 0.0


def test_indicator_map_keeps_the_shortest_boundary_that_fits_the_noise():
    model = _square_data_model()  # noise-free data of the 5 x 5 square
    truth = np.zeros((21, 21))
    truth[8:13, 9:14] = 1.0
    far = truth.copy()
    far[0:2, 0:2] = 1.0  # a corner few robots reach: J near the square's, a longer boundary
    cut = truth.copy()
    cut[8, 9:14] = 0.0  # shorter, but misses one row's worth of robots
    J_cut = model.objective(cut, regularization=0.0)
    ind = indicator_map(model, far, [0, 1, 2], regularization=0.0, candidates=np.stack([cut, 0.6 * truth]),
                        noise=J_cut / 2)  # the bound, 1.5 x noise, is below J_cut
    assert model.objective(far, regularization=0.0) < 0.01 * J_cut and perimeter(cut, h=model.h) < ind.perimeter_m
    assert np.array_equal(ind.K, truth) and ind.source == 1 and ind.threshold <= 0.6
    assert ind.objective == pytest.approx(model.objective(truth, regularization=0.0), abs=1e-15)
    assert ind.perimeter_m == perimeter(truth, h=model.h)
    # a tolerance that admits the cut square keeps it
    assert np.array_equal(indicator_map(model, far, [0, 1, 2], regularization=0.0, candidates=cut[None], noise=J_cut / 2,
                                        tolerance=2.01).K, cut)
    # nothing fits: the level set of the estimate with the lowest J, as without noise
    none = indicator_map(model, 0.5 * cut, [0, 1, 2], regularization=0.0, candidates=np.stack([far]), noise=1e-30)
    plain = indicator_map(model, 0.5 * cut, [0, 1, 2], regularization=0.0)
    assert none.source is None and np.array_equal(none.K, plain.K) and np.array_equal(plain.K, cut)
    assert none.objective == plain.objective == min(plain.objective_by_threshold.values())


def test_indicator_map_leaves_the_corners_to_the_data_by_cell_edges():
    """Cutting a corner cell off the square leaves its cell-edge length as it is, so the data keep
    the corner; Crofton's length is shorter without it, and a tolerance that admits the cut keeps it."""
    model = _square_data_model()  # noise-free data of the 5 x 5 square
    truth = np.zeros((21, 21))
    truth[8:13, 9:14] = 1.0
    corner = truth.copy()
    corner[8, 9] = 0.0
    h = model.h
    assert perimeter(corner, h=h) == perimeter(truth, h=h)
    assert perimeter(corner, h=h, metric="crofton") < perimeter(truth, h=h, metric="crofton")
    noise = model.objective(corner, regularization=0.0)  # the bound, 1.5 x noise, admits both
    candidates = np.stack([corner, truth])
    axis = indicator_map(model, 0.2 * truth, [0, 1, 2], regularization=0.0, candidates=candidates, noise=noise)
    crofton = indicator_map(model, 0.2 * truth, [0, 1, 2], regularization=0.0, candidates=candidates, noise=noise,
                            metric="crofton")
    assert np.array_equal(axis.K, truth) and np.array_equal(crofton.K, corner)


SMALL = """seed = 2
[domain]
builtin = "center-square"
[pde]
robots = 300
duration_s = 40.0
micro_grid = 11
macro_grid = 21
max_iter = 10
discrepancy = 1.0
[[pde.deployments]]
start_m = [0.15, 0.5]
heading_deg = 0.0
[[pde.deployments]]
start_m = [0.5, 0.15]
heading_deg = 90.0
"""


def test_cli_pde(tmp_path, capsys):
    from swarmmap.cli import main
    from swarmmap.io.runfiles import read_feature

    (tmp_path / "p.toml").write_text(SMALL)
    assert main(["--quiet", "pde", str(tmp_path / "p.toml"), "--out", str(tmp_path / "run")]) == 0
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert {"objective_initial", "objective_final", "iterations", "pde_solves", "iou", "deployments_used"} <= set(s)
    assert s["objective_final"] <= s["objective_initial"] and s["deployments_used"] == 2
    # two deployments locate the 0.2 m centre square: K >= 0.5 and the indicator overlap it (0.33, 0.36 at seed 2)
    assert s["iou"] >= 0.25 and s["indicator_iou"] >= 0.3
    assert 0.0 < s["objective_truth"] < s["objective_initial"]
    # the tube run reaches the noise level (then the empty start is not run) or both run
    reached = s["objective_by_start"]["tube"] <= s["discrepancy"] * s["objective_noise"]
    assert set(s["objective_by_start"]) == ({"tube"} if reached else {"tube", "empty"})
    assert s["objective_final"] == s["objective_by_start"][s["start"]] == min(s["objective_by_start"].values())
    assert s["indicator_threshold"] in INDICATOR_LEVELS and s["indicator_objective"] > 0.0
    z = read_feature(tmp_path / "run")
    assert z["K"].shape == z["indicator"].shape == (21, 21)
    if s["indicator_source"] == "final":
        assert np.array_equal(z["indicator"], z["K"] >= s["indicator_threshold"])
    assert s["indicator_perimeter_m"] == perimeter(z["indicator"], h=1.0 / 21)
    assert s["indicator_iou"] == iou(z["indicator"], z["truth"])
    for f in ("feature", "objective", "active_fraction"):
        assert (tmp_path / "run" / "figures" / f"{f}.png").is_file()
    (tmp_path / "bad.toml").write_text(SMALL.replace("start_m = [0.15, 0.5]", "start_m = [1.5, 0.5]"))
    assert main(["--quiet", "pde", str(tmp_path / "bad.toml"), "--out", str(tmp_path / "x")]) == 2
    assert "pde.deployments[0].start_m" in capsys.readouterr().err
    for line, key in (('sensing = "sonar"', "pde.sensing"), ("tube_loss_quantile = 1.5", "pde.tube_loss_quantile"),
                      ("sensing_range_m = -0.01", "pde.sensing_range_m"),
                      ("discrepancy = -1.0", "pde.discrepancy"), ("indicator_tolerance = -1.0", "pde.indicator_tolerance"),
                      ('indicator_perimeter = "euclid"', "pde.indicator_perimeter"),
                      ("initial_guesses = []", "pde.initial_guesses"),
                      ('initial_guesses = ["zero"]', "pde.initial_guesses")):
        (tmp_path / "bad.toml").write_text(SMALL.replace("discrepancy = 1.0", line))
        assert main(["scenario", "check", str(tmp_path / "bad.toml")]) == 2
        assert key in capsys.readouterr().err


def test_invert_counts_its_own_solves_and_leaves_the_models_counter_running():
    model = _square_data_model()
    model.objective(np.zeros((21, 21)))  # 3 forward solves before the inversion
    before = model.solves
    inv = invert(model, max_iter=5, regularization=1e-3, starts=("empty",))
    assert before == 3 and model.solves == before + inv.pde_solves and inv.pde_solves > 0


def test_deployments_that_miss_the_feature_are_a_clear_error(tmp_path, capsys):
    from swarmmap.cli import main

    away = SMALL.replace("heading_deg = 0.0", "heading_deg = 180.0").replace("heading_deg = 90.0", "heading_deg = 270.0")
    (tmp_path / "p.toml").write_text(away.replace("duration_s = 40.0", "duration_s = 10.0"))
    assert main(["-q", "pde", str(tmp_path / "p.toml"), "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert "pde.min_transitions = 0.02" in err and "internal error" not in err and not (tmp_path / "run").exists()


def test_measured_active_fractions_replace_the_simulated_ones(tmp_path):
    """Deployments given as CSVs of g(t) (measured data) build the same model as the simulation
    that wrote them; a bad file is refused naming its key."""
    from dataclasses import replace

    import tomllib

    import tomli_w

    from swarmmap.cli import main
    from swarmmap.errors import LogFormatError
    from swarmmap.pde.experiment import build_model, read_active_fraction
    from swarmmap.scenario import build_domain, load_any_scenario, parse_pde_scenario, scenario_to_toml

    sc = load_any_scenario("adr-corner-square")
    sc = replace(sc, pde=replace(sc.pde, robots=200, deployments=sc.pde.deployments[:3]))
    dom = build_domain(sc.domain)
    simulated, _ = build_model(dom, sc.pde, seed=sc.seed)
    for i, d in enumerate(simulated.deps):
        (tmp_path / f"g{i}.csv").write_text("t_s,g\n" + "\n".join(f"{float(t)!r},{float(g)!r}" for t, g in zip(d.times, d.g)) + "\n")
    data = tomllib.loads(scenario_to_toml(sc))
    for i, d in enumerate(data["pde"]["deployments"]):
        d["data"] = f"g{i}.csv"
    measured = parse_pde_scenario(data, base_dir=tmp_path)
    model, _ = build_model(dom, measured.pde, seed=sc.seed + 1)  # no random draw is made for measured data
    assert all(np.array_equal(a, b) for a, b in zip(model.g, simulated.g))
    (tmp_path / "g0.csv").write_text("t_s,g\n0.0,0.5\n1.0,1.5\n")
    with pytest.raises(LogFormatError, match=r"pde.deployments\[0\].data = .*row 1 \(t_s = 1.0, g = 1.5\)"):
        build_model(dom, measured.pde)
    (tmp_path / "s.toml").write_text(tomli_w.dumps(data))
    assert main(["-q", "pde", str(tmp_path / "s.toml"), "--out", str(tmp_path / "out")]) == 2
    assert not (tmp_path / "out").exists()


def _sparse_objective_and_gradient(model, K, i):
    """The sparse-matrix step loop the fused sweeps replaced: the reference."""
    A = model.step_matrix(i)
    E = np.exp(-model.k * K * model.dt)
    m = model.m0[i].copy()
    states = [m]
    for _ in range(model.steps):
        m = E * (A @ m)
        states.append(m)
    states = np.array(states)
    G = states.sum(axis=1)
    w_t = np.full(model.steps + 1, model.dt)
    r = G - model.g[i]
    lam = w_t[-1] * r[-1] * np.ones_like(K)
    acc = lam * states[-1]
    At = A.T.tocsr()
    for n in range(model.steps - 1, 0, -1):
        lam = w_t[n] * r[n] + At @ (E * lam)
        acc += lam * states[n]
    return G, 0.5 * float(np.sum(w_t * r * r)), -model.k * model.dt * acc


def test_the_fused_sweeps_equal_the_sparse_matrix_loop():
    """forward_sweep / adjoint_sweep against the sparse step matrix: the same G, J and gradient to
    round-off, for advection in every direction (upwind on both sides) and a random K."""
    from swarmmap.pde.model import square_grid

    rng = np.random.default_rng(5)
    grid = square_grid(21, 1.0)
    deps = [Deployment((0.3, 0.6), (0.012 * np.cos(a), 0.012 * np.sin(a)), 0.05) for a in (0.3, 2.0, 3.9, 5.5)]
    model = ADRModel(grid, deps, diffusion_m2_per_s=5e-4, rate_per_s=20.0, duration_s=20.0)
    K = rng.random(21 * 21)
    for i in range(len(deps)):
        model.g[i] = model.forward(np.zeros_like(K), i)[0] * 0.9
        G_ref, J_ref, g_ref = _sparse_objective_and_gradient(model, K, i)
        G, _ = model.forward(K, i)
        J, g = model.objective_and_gradient(K, use=[i])
        assert np.allclose(G, G_ref, rtol=1e-12, atol=1e-15) and J == pytest.approx(J_ref, rel=1e-10)
        assert np.allclose(g, g_ref, rtol=1e-9, atol=1e-15 * np.abs(g_ref).max())


def test_the_checkpoint_spacing_does_not_change_the_gradient():
    """The adjoint recomputes the states between checkpoints with the same kernel, so J and the
    gradient are the same bits whether it keeps every state, every 2nd, every 7th or only the
    first, and whichever the timing chooses (both are tried in the first calls)."""
    rng = np.random.default_rng(8)
    model = _model(17, [Deployment((0.4, 0.3), (0.01, 0.006), 0.06), Deployment((0.6, 0.7), (-0.008, 0.0), 0.05)])
    K = rng.random(17 * 17)
    for i in range(2):
        model.g[i] = model.forward(np.zeros_like(K), i)[0] * 0.9
    sqrt_steps = int(np.ceil(np.sqrt(model.steps)))
    assert model.spacing_options(2) == (1, sqrt_steps)  # every state fits ALL_STATES_BYTES
    model.checkpoint_every = 7
    ref = model.objective_and_gradient(K)
    model.checkpoint_every = None
    for _ in range(2 * SpacingTuner.BURST + 1):
        J, g = model.objective_and_gradient(K)
        assert J == ref[0] and np.array_equal(g, ref[1])
    tuner = model._tuners[(2, min(2, numba.get_num_threads()), (1, sqrt_steps))]
    assert tuner.seconds[1] and tuner.seconds[sqrt_steps]
    for every in (2, model.steps):
        model.checkpoint_every = every
        assert model.spacing_options(2) == (every,)
        J, g = model.objective_and_gradient(K)
        assert J == ref[0] and np.array_equal(g, ref[1])
    # a process pool's task pickles the model: without the states it keeps between evaluations
    assert model._kept and not pickle.loads(pickle.dumps(model))._kept


def test_the_spacing_tuner_takes_the_faster_and_tries_the_other_again():
    """Each option a burst of BURST calls at first, then the fastest by the median of its latest
    SAMPLES times, each taken after WARM calls in a row of it, so that neither a cold start nor
    one slow run decides; a burst of the other every RETRY calls; and a change of which is faster
    is followed."""
    B, W, R = SpacingTuner.BURST, SpacingTuner.WARM, SpacingTuner.RETRY
    tuner = SpacingTuner((1, 24))
    cost = {1: 2.0, 24: 3.0}
    chosen, streak, timed_1 = [], 0, 0
    for call in range(2 * B + 3 * (R + B)):
        if call == 2 * B + R + B:
            cost = {1: 5.0, 24: 3.0}  # another job's load slows the states kept in cache
        o = tuner.choose()
        streak = streak + 1 if chosen and chosen[-1] == o else 0
        chosen.append(o)
        # every state kept runs slowly for its first calls after a pause (cold), and once spikes
        cold = 4.0 * max(0, W - 1 - streak) if o == 1 else 0.0
        timed_1 += o == 1 and streak >= W
        spike = 10.0 if (o == 1 and streak >= W and timed_1 == B - W) else 0.0  # its burst's last
        tuner.record(o, cost[o] + cold + spike)
    assert chosen[:2 * B] == [1] * B + [24] * B
    settled = chosen[2 * B:2 * B + R + B]
    assert settled == [1] * R + [24] * B  # the faster, then a burst of the other
    later = chosen[2 * B + R + B + W + 2:]  # W cold calls of 1, then two at its new cost move its median
    runs_of_1 = [len(list(g)) for o, g in itertools.groupby(later) if o == 1]
    assert runs_of_1 and all(n == B for n in runs_of_1)  # once slower, 1 runs only in its bursts
    assert tuner.best() == 24


@pytest.mark.parametrize("extra", [2, 3])
def test_the_wavefront_sweep_gives_the_flat_loops_bits(extra):
    """From WAVE_MIN_SIDE padded cells a side the forward sweep runs several steps a pass in bands
    of rows (temporal blocking), into every state or into a ring: its states and G are the bits of
    one step at a time over the whole grid (a loop here over the same step kernel and sum), with
    a last pass shorter than the others; J and the gradient are the same bits with every state
    kept and with checkpoints."""
    from swarmmap.pde._sweeps import WAVE_MIN_SIDE, WAVE_STEPS, _forward_step, _sum, forward_sweep

    rng = np.random.default_rng(11)
    n = WAVE_MIN_SIDE + extra  # 2: the last pass's last band starts on the grid's last row
    N = n + 2
    model = _model(n, [Deployment((0.3, 0.6), (0.01, -0.007), 0.06), Deployment((0.7, 0.4), (-0.012, 0.004), 0.05)],
                   T=2.5, k=4.0)
    assert 1 in model.spacing_options(2) and model.steps % WAVE_STEPS != 0
    K = rng.random(n * n)
    for i in range(2):
        model.g[i] = model.forward(np.zeros_like(K), i)[0] * 0.9
    E, diag, (xa, xb, ya, yb) = model._E(K), model.diags[0], model.faces[0]
    flat = np.zeros((model.steps + 1, N * N))
    flat[0] = model._m0_padded[0]
    for k in range(model.steps):
        _forward_step(flat[k], N, ya, xa, xb, yb, diag, E, flat[k + 1])
    G_flat = np.array([_sum(m) for m in flat])
    kept, G = np.empty((model.steps + 1, N * N)), np.empty(model.steps + 1)
    forward_sweep(model._m0_padded[0], E, diag, N, model.steps, xa, xb, ya, yb, 1, kept, G)
    assert np.array_equal(G, G_flat) and np.array_equal(kept, flat)
    every_7th, G = np.empty((model.steps // 7 + 1, N * N)), np.empty(model.steps + 1)  # through a ring
    forward_sweep(model._m0_padded[0], E, diag, N, model.steps, xa, xb, ya, yb, 7, every_7th, G)
    assert np.array_equal(G, G_flat) and np.array_equal(every_7th, flat[::7])
    ref = model.objective_and_gradient(K)
    model.checkpoint_every = 5
    J, g = model.objective_and_gradient(K)
    assert J == ref[0] and np.array_equal(g, ref[1])


def test_models_beyond_the_state_budget_keep_checkpoints(monkeypatch):
    import swarmmap.pde.model as pde_model

    model = _model(17, [Deployment((0.4, 0.3), (0.01, 0.006), 0.06)])
    one = (model.steps + 1) * 19 ** 2 * 8  # one worker's states
    monkeypatch.setattr(pde_model, "ALL_STATES_BYTES", 2 * one)
    assert model.spacing_options(2) == (1, int(np.ceil(np.sqrt(model.steps))))
    assert model.spacing_options(3) == (int(np.ceil(np.sqrt(model.steps))),)


def test_the_padded_diagonal_is_the_step_matrix_diagonal():
    """step_diagonal (the sweeps' padded layout, 0 on the frame) against the sparse step's
    diagonal, for advection both ways; padded and unpadded are inverses."""
    from swarmmap.pde._sweeps import padded, step_diagonal, unpadded

    model = _model(9, [Deployment((0.5, 0.5), (0.02, -0.03), 0.1)])
    d = step_diagonal(9, *model.faces[0])
    assert np.allclose(unpadded(d, 9), model.step_matrix(0).diagonal(), rtol=0, atol=1e-15)
    frame = np.ones((11, 11), bool)
    frame[1:-1, 1:-1] = False
    assert np.all(d.reshape(11, 11)[frame] == 0.0)
    x = np.random.default_rng(1).random(81)
    assert np.array_equal(unpadded(padded(x, 9), 9), x)
