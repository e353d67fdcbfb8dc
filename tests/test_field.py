import json

import numpy as np
import pytest
from scipy import integrate, linalg

from swarmmap import field as fd
from swarmmap.errors import ParameterError
from swarmmap.field import dynamics as dy
from swarmmap.field import fields, network, observability as ob
from swarmmap.field.reconstruct import gradient, objective


@pytest.mark.parametrize("l", [3, 7, 10])
def test_laplacian_spectra_match_closed_forms(l):
    chain, grid = network.chain_network(l), network.grid_network(l)
    np.testing.assert_allclose(np.linalg.eigvalsh(chain.laplacian.toarray()), network.path_eigenvalues(l * l), atol=1e-10)
    np.testing.assert_allclose(np.linalg.eigvalsh(grid.laplacian.toarray()), network.grid_eigenvalues(l), atol=1e-10)
    assert grid.laplacian.sum() == pytest.approx(0.0) and chain.laplacian.diagonal().max() == 2


@pytest.mark.parametrize("make", [network.chain_network, network.grid_network])
def test_dct_basis_diagonalises_the_laplacian(rng, make):
    net = make(6)
    b = dy.spectral_basis(net)
    x = rng.normal(size=net.n)
    np.testing.assert_allclose(b.from_spectral(b.lam * b.to_spectral(x)), net.laplacian @ x, atol=1e-12)
    np.testing.assert_allclose(b.from_spectral(b.to_spectral(x)), x, atol=1e-12)


def _random_net(rng, n=14):
    while True:
        try:
            return network.random_network(rng.random((n, 2)), 0.45)
        except ParameterError:
            continue


def _quadrature_trace(net, acc, T):
    L = net.laplacian.toarray()
    C = np.zeros((len(acc), net.n))
    C[np.arange(len(acc)), acc] = 1.0
    val, _ = integrate.quad(lambda t: np.trace(C @ linalg.expm(-2 * L * t) @ C.T), 0, T, epsabs=1e-11, epsrel=1e-11, limit=200)
    return val


@pytest.mark.parametrize("which", ["chain", "grid", "random"])
def test_gramian_trace_equals_quadrature(rng, which):
    net = {"chain": lambda: network.chain_network(3), "grid": lambda: network.grid_network(3),
           "random": lambda: _random_net(rng)}[which]()
    acc = np.sort(rng.choice(net.n, 4, replace=False))
    T = 5.0
    assert ob.gramian_trace(dy.spectral_basis(net), acc, T) == pytest.approx(_quadrature_trace(net, acc, T), rel=1e-8)


def test_bounds_sandwich_the_trace(rng):
    for _ in range(40):
        net = _random_net(rng, n=int(rng.integers(6, 25)))
        k = int(rng.integers(1, net.n))
        acc = np.sort(rng.choice(net.n, k, replace=False))
        T = float(rng.uniform(1, 60))
        b = dy.spectral_basis(net)
        lo, hi = ob.trace_bounds(b.lam, k, T)
        tr = ob.gramian_trace(b, acc, T)
        assert lo - 1e-9 <= tr <= hi + 1e-9


def test_large_n_upper_bounds_approach_theorem_8():
    n, k, T = 2500, 20, 50.0
    lo, hi = ob.trace_bounds(network.path_eigenvalues(n), k, T)
    assert ob.chain_upper_large_n(n, k, T) == pytest.approx(hi, rel=0.02)
    assert ob.laplacian_energy(network.path_eigenvalues(16)) > ob.laplacian_energy(network.grid_eigenvalues(4))


@pytest.mark.parametrize("which", ["grid", "chain", "dense", "krylov"])
def test_adjoint_gradient_matches_finite_differences(rng, which, monkeypatch):
    if which in ("dense", "krylov"):
        net = _random_net(rng, n=12)
        if which == "krylov":
            monkeypatch.setattr(dy, "DENSE_LIMIT", 0)
    else:
        net = {"grid": network.grid_network, "chain": network.chain_network}[which](4)
    acc = np.arange(5)
    dyn = dy.Dynamics(net, acc, dy.Sampling.uniform(3.0, 10.0))
    assert (dyn.basis is None) == (which == "krylov")
    x = rng.normal(size=net.n)
    y = rng.normal(size=(len(dyn.s.times), len(acc)))
    g = gradient(dyn, x, y, 1e-3)
    h = 1e-6
    fdiff = np.array([(objective(dyn, x + h * e, y, 1e-3) - objective(dyn, x - h * e, y, 1e-3)) / (2 * h)
                      for e in np.eye(net.n)])
    np.testing.assert_allclose(g, fdiff, rtol=1e-6, atol=1e-8)


def test_krylov_and_spectral_forward_agree(rng, monkeypatch):
    net = _random_net(rng, n=15)
    acc = np.arange(4)
    s = dy.Sampling.uniform(2.0, 10.0)
    x = rng.normal(size=net.n)
    a = dy.Dynamics(net, acc, s).forward(x)
    monkeypatch.setattr(dy, "DENSE_LIMIT", 0)
    b = dy.Dynamics(net, acc, s).forward(x)
    np.testing.assert_allclose(a, b, atol=1e-10)


def test_noise_free_reconstruction_is_accurate(rng):
    net = network.grid_network(4)
    acc = network.accessible_nodes(net, "side", 6, side="left")
    dyn = dy.Dynamics(net, acc, dy.Sampling.uniform(20.0, 10.0))
    x0 = rng.normal(size=net.n)
    rec = fd.reconstruct(dyn, dyn.forward(x0), regularization=1e-12, tol=1e-13, max_iter=500)
    assert np.linalg.norm(rec.x0 - x0) / np.linalg.norm(x0) < 1e-4
    gd = fd.reconstruct(dyn, dyn.forward(x0), regularization=1e-12, solver="gradient-descent", tol=1e-6, max_iter=100)
    assert gd.residuals[-1] < gd.residuals[0] and gd.objective_final < gd.objective_initial


def test_process_noise_and_measurement_noise_are_seeded():
    net = network.grid_network(5)
    dyn = dy.Dynamics(net, np.arange(5), dy.Sampling.uniform(5.0, 10.0))
    x0 = np.ones(net.n)
    a = dyn.simulate(x0, process_std=0.1, measurement_std=0.01, rng=3)
    b = dyn.simulate(x0, process_std=0.1, measurement_std=0.01, rng=3)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_allclose(dyn.simulate(x0), 1.0)  # the consensus value of a constant field


def test_accessible_choices():
    net = network.grid_network(5)
    assert list(network.accessible_nodes(net, "first-k", 3)) == [0, 1, 2]
    assert list(network.accessible_nodes(net, "side", 5, side="left")) == [0, 5, 10, 15, 20]
    with pytest.raises(ParameterError, match="spec"):
        network.accessible_nodes(net, [0, 0, 1], 0)


def test_gridded_csv_with_missing_cells(tmp_path):
    rows = ["x,y,v"] + [f"{x},{y},{x + 10 * y}" for x in range(5) for y in range(5) if (x, y) != (2, 2)]
    (tmp_path / "f.csv").write_text("\n".join(rows) + "\n")
    xs, ys, g = fields.read_gridded_csv(tmp_path / "f.csv", ["x", "y", "v"])
    assert np.isnan(g[2, 2]) and g[1, 3] == 13.0
    pts = np.array([[0.5, 0.5], [2.0, 2.2]])
    with pytest.raises(ParameterError, match="node 1"):
        fields.sample_gridded(xs, ys, g, pts)
    out = fields.sample_gridded(xs, ys, g, pts, missing="nearest")
    assert out[0] == pytest.approx(5.5) and np.isfinite(out[1])
    with pytest.raises(ParameterError, match="columns"):
        fields.read_gridded_csv(tmp_path / "f.csv", ["x", "y", "nope"])


def test_woa13_salinity_region(shared_data):
    path = shared_data / "env_fields" / "woa13_surface" / "woa13_surface_salinity_temperature.csv"
    xs, ys, g = fields.read_gridded_csv(path, ["longitude_deg", "latitude_deg", "salinity_psu"])
    net = network.grid_network(10, region=(-60, -30, 20, 40))
    s = fields.sample_gridded(xs, ys, g, net.positions)
    assert 34 < s.min() < s.max() < 38


def test_thesis_reproduction_chain_vs_grid(tmp_path):
    from swarmmap.cli import main

    out = {}
    for name in ("field-gaussian-chain", "field-gaussian-grid"):
        assert main(["--quiet", "field", name, "--out", str(tmp_path / name)]) == 0
        out[name] = json.loads((tmp_path / name / "summary.json").read_text())
    chain, grid = out["field-gaussian-chain"], out["field-gaussian-grid"]
    assert grid["relative_error"] < 0.2 * chain["relative_error"]
    assert grid["relative_error"] < grid["baseline_relative_error"]
    for s in (chain, grid):
        assert s["n_nodes"] == 100 and s["accessible"] == 30
        assert s["bound_lower"] <= s["gramian_trace"] <= s["bound_upper"]
    assert (tmp_path / "field-gaussian-grid" / "figures" / "field.png").is_file()
    assert main(["--quiet", "field", "analyze", "--out", str(tmp_path / "an")]) == 0
    a = json.loads((tmp_path / "an" / "summary.json").read_text())
    for rows in a["gramian"].values():  # [ratio, trace, lower, upper] (Fig. 8.5)
        r = np.array(rows)
        assert np.all(r[:, 2] <= r[:, 1] + 1e-9) and np.all(r[:, 1] <= r[:, 3] + 1e-9) and np.all(np.diff(r[:, 1]) > 0)
    chain, grid_e = np.array(a["energy"]["chain"]), np.array(a["energy"]["grid"])  # Fig. 8.6: the grid's is lower
    assert np.all(grid_e[:, 1] < chain[:, 1])
    assert main(["--quiet", "field", "demo", "--out", str(tmp_path / "x")]) == 2


@pytest.mark.parametrize("text, key", [
    ("[field]\nk = 500\n", "field.k"),
    ("[field]\nsource = 'csv'\ncsv = 'nowhere.csv'\ncolumns = ['a', 'b', 'c']\n", "field.csv"),
    ("[field]\nnetwork = 'ring'\n", "field.network"),
    ("[field]\nregion = [1.0, 0.0, 0.0, 1.0]\n", "field.region"),
    ("[field]\nbumps = [[0.5, 0.5, 0.1]]\n", "field.bumps[0]"),
])
def test_bad_field_scenarios(tmp_path, capsys, text, key):
    from swarmmap.cli import main

    (tmp_path / "f.toml").write_text(text)
    assert main(["scenario", "check", str(tmp_path / "f.toml")]) == 2
    assert key in capsys.readouterr().err


def test_process_noise_variance_matches_eq_8_20():
    """dX = -L X dt + s dW from X(0) = 0: Var X_i(T) = s^2 sum_j V_ij^2 (1 - exp(-2 lambda_j T)) / (2 lambda_j),
    s^2 T for lambda = 0 (Ornstein-Uhlenbeck per mode)."""
    net = network.chain_network(2)  # 4 nodes in a chain
    dyn = dy.Dynamics(net, np.arange(4), dy.Sampling.uniform(2.0, 5.0))
    s_noise, T, reps = 0.3, 2.0, 4000
    rng = np.random.default_rng(8)
    final = np.array([dyn.simulate(np.zeros(4), process_std=s_noise, rng=rng)[-1] for _ in range(reps)])
    lam, V = np.linalg.eigh(net.laplacian.toarray())
    c = np.where(lam > 1e-12, -np.expm1(-2 * np.clip(lam, 1e-12, None) * T) / (2 * np.clip(lam, 1e-12, None)), T)
    expected = s_noise ** 2 * (V ** 2) @ c
    se = expected * np.sqrt(2.0 / reps)  # the standard error of a sample variance of Gaussians
    np.testing.assert_array_less(np.abs(final.var(axis=0) - expected), 4 * se)
    assert np.abs(final.mean(axis=0)).max() < 4 * np.sqrt(expected.max() / reps)


def test_shipped_salinity_excerpt_is_the_shared_data(shared_data):
    """The package's WOA13 excerpt (scenario/builtin/data) repeats the shared file's rows over its region."""
    from importlib import resources

    import pyarrow.csv as pacsv

    shipped = pacsv.read_csv(resources.files("swarmmap.scenario.builtin") / "data" / "woa13_surface_61W29W_19N41N.csv")
    full = pacsv.read_csv(shared_data / "env_fields" / "woa13_surface" / "woa13_surface_salinity_temperature.csv")
    lon, lat = (full.column(c).to_numpy() for c in ("longitude_deg", "latitude_deg"))
    sel = (lon >= -61) & (lon <= -29) & (lat >= 19) & (lat <= 41)
    assert shipped.num_rows == int(sel.sum()) == 704
    for c in full.column_names:
        np.testing.assert_array_equal(shipped.column(c).to_numpy(), full.column(c).to_numpy()[sel])


def test_measured_readings_reconstruct_as_the_simulated_ones(tmp_path):
    """A simulated run's readings written as a CSV and read back as measured data give the same
    reconstruction, with no truth compared; a gap in the readings is refused naming the node."""
    import tomllib
    from dataclasses import replace

    import tomli_w

    from swarmmap.cli import main
    from swarmmap.field.experiment import estimate_field
    from swarmmap.scenario import load_any_scenario, scenario_to_toml

    sc = load_any_scenario("field-gaussian-grid")
    sc = replace(sc, field=replace(sc.field, duration_s=5.0, rate_hz=4.0))
    sim = estimate_field(sc.field, seed=sc.seed)
    rows = [f"{float(t)!r},{int(n)},{float(v)!r}" for k, t in enumerate(sim.dynamics.s.times)
            for n, v in zip(sim.accessible, sim.y_hat[k])]
    (tmp_path / "r.csv").write_text("t_s,node,value\n" + "\n".join(rows) + "\n")
    data = tomllib.loads(scenario_to_toml(sc))
    data["field"]["readings"] = "r.csv"
    (tmp_path / "s.toml").write_text(tomli_w.dumps(data))
    assert main(["-q", "field", str(tmp_path / "s.toml"), "--out", str(tmp_path / "out")]) == 0
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["rmse"] is None and s["accessible"] == len(sim.accessible)
    from swarmmap.io.runfiles import read_field

    z = read_field(tmp_path / "out")
    assert np.allclose(z["x_estimate"], sim.reconstruction.x0, rtol=1e-9, atol=1e-12) and "x_true" not in z
    (tmp_path / "r.csv").write_text("t_s,node,value\n" + "\n".join(rows[:-1]) + "\n")
    assert main(["-q", "field", str(tmp_path / "s.toml"), "--out", str(tmp_path / "bad")]) == 2
    assert not (tmp_path / "bad").exists()


def test_a_shown_builtin_scenario_runs_where_it_is_saved(tmp_path, capsys, monkeypatch):
    """``scenario show field-salinity-grid > s.toml`` names the packaged CSV by a package: path."""
    from swarmmap.cli import main

    assert main(["scenario", "show", "field-salinity-grid"]) == 0
    (tmp_path / "s.toml").write_text(capsys.readouterr().out.replace("duration_s = 50.0", "duration_s = 5.0"))
    monkeypatch.chdir(tmp_path)
    assert main(["-q", "field", "s.toml", "--out", str(tmp_path / "out")]) == 0
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["accessible"] == 30


def test_the_field_over_time_is_the_matrix_exponential_of_both_initial_fields():
    """FieldEstimate.over_time (the report's slider) against e^{-L t} x0 by scipy.linalg.expm, for
    the true field and the reconstructed one; at t = 0 both are the initial fields."""
    from scipy.linalg import expm

    from swarmmap.field.config import FieldConfig
    from swarmmap.field.experiment import estimate_field

    r = estimate_field(FieldConfig(network="grid", side=5, duration_s=5.0, k=8), seed=3)
    times, truth, est = r.over_time(frames=4)
    np.testing.assert_allclose(times, [0.0, 5 / 3, 10 / 3, 5.0])
    np.testing.assert_allclose(truth[0], r.x_true)
    np.testing.assert_allclose(est[0], r.reconstruction.x0)
    L = r.network.laplacian.toarray()
    for t, a, b in zip(times, truth, est):
        np.testing.assert_allclose(a, expm(-L * t) @ r.x_true, atol=1e-9)
        np.testing.assert_allclose(b, expm(-L * t) @ r.reconstruction.x0, atol=1e-9)
