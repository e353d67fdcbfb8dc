from dataclasses import replace

import numpy as np
import pytest
from scipy import stats

from swarmmap import domains as dm
from swarmmap.errors import LogFormatError, ScenarioError
from swarmmap.poselog import PoseLog, read_parquet, write_parquet
from swarmmap.sim import LocalizationConfig, SwarmConfig, World, init_state, simulate, sort_by_cell, step


def _run_steps(domain, swarm, loc, seed, check):
    rng = np.random.default_rng(seed)
    world = World.build(domain, swarm)
    state = init_state(world, swarm, loc, rng)
    check(state)
    for k in range(int(round(swarm.duration_s / swarm.dt_s))):
        if k % 16 == 0:
            state = sort_by_cell(state, world)
        state = step(state, world, swarm, loc, rng)
        check(state)
    return state


def _cave(shared):
    from swarmmap.io.images import read_image_domain

    return read_image_domain(shared / "stage_bitmaps" / "cave.png", size_m=(16.0, 16.0))


@pytest.mark.parametrize("name, avoidance, stream", [
    ("two-obstacles", "random", "numpy"), ("two-obstacles", "reflect", "numpy"),
    ("five-small-squares", "random", "numpy"),
    ("four-obstacles", "reflect", "numpy"), ("complex-20m", "random", "numpy"), ("l-shape", "random", "numpy"),
    ("cave", "random", "numpy"), ("four-obstacles", "reflect", "counter"), ("complex-20m", "random", "counter"),
])
def test_no_robot_ever_inside_an_obstacle(name, avoidance, stream, request):
    d = _cave(request.getfixturevalue("shared_data")) if name == "cave" else dm.builtin(name)
    robots = 120 if d.size_m[0] > 5 else 60
    swarm = SwarmConfig(robots=robots, duration_s=40.0, avoidance=avoidance, start="uniform", random_stream=stream)
    loc = LocalizationConfig(model="odometry")

    def check(state):
        assert d.is_free(state.true_xy).all()
        assert np.all(np.linalg.eigvalsh(state.cov) > 0)
        np.testing.assert_array_equal(state.cov, np.swapaxes(state.cov, 1, 2))

    _run_steps(d, swarm, loc, 3, check)


def test_same_seed_gives_identical_parquet(tmp_path):
    d = dm.builtin("three-obstacles")
    swarm = SwarmConfig(robots=30, duration_s=20.0, loss_fraction=0.2)
    for model in ("odometry", "rssi"):
        paths = []
        for k in range(2):
            log = simulate(d, swarm, LocalizationConfig(model=model), rng=np.random.default_rng(42)).log
            paths.append(write_parquet(tmp_path / f"{model}{k}.parquet", log))
        assert paths[0].read_bytes() == paths[1].read_bytes()
        other = simulate(d, swarm, LocalizationConfig(model=model), rng=np.random.default_rng(43)).log
        assert not np.array_equal(other["x"], log["x"])
        back = read_parquet(paths[0])
        np.testing.assert_array_equal(back["cxy"], log["cxy"])


def test_robot_loss_stops_recording():
    swarm = SwarmConfig(robots=40, duration_s=30.0, loss_fraction=0.5)
    sim = simulate(dm.builtin("empty"), swarm, LocalizationConfig(), rng=5)
    log, state = sim.log, sim.final_state
    last_t = np.array([log["t"][log["robot"] == r].max() for r in range(40)])
    assert np.sum(last_t < 30.0) == 20
    assert np.isinf(state.lost_at_s).sum() == 20


NEES_DOMAIN = dm.from_shapes((4.0, 4.0), obstacles=[[(1.5, 1.5), (2.5, 1.5), (2.5, 2.5), (1.5, 2.5)]],
                             transmitters=[dm.Transmitter((-1.0, -1.0)), dm.Transmitter((5.0, -1.0))])


@pytest.fixture(scope="module")
def runs():
    out = {}
    for model in ("odometry", "odometry+boundary-fix", "rssi", "exact"):
        swarm = SwarmConfig(robots=300, duration_s=120.0, record_every_s=10.0, start="uniform")
        out[model] = simulate(NEES_DOMAIN, swarm, LocalizationConfig(model=model), rng=2026).log
    return out


@pytest.mark.parametrize("model", ["odometry", "odometry+boundary-fix", "rssi"])  # exact is chi-square by construction
def test_nees_in_chi2_band(runs, model):
    log = runs[model]
    n = 300
    lo, hi = stats.chi2.ppf([0.025, 0.975], 2 * n) / n  # the 95 % band of a mean of n chi-square(2)
    sel = log["t"] == 120.0
    assert sel.sum() == n
    assert lo <= log.nees()[sel].mean() <= hi, model


def _sigma(log, t):
    sel = log["t"] == t
    return np.sqrt(0.5 * (log["cxx"][sel] + log["cyy"][sel])).mean()


def test_type2_grows_type1_and_rssi_stay_bounded(runs):
    s2 = [_sigma(runs["odometry"], t) for t in (30.0, 60.0, 120.0)]
    assert s2[0] < s2[1] < s2[2] and s2[2] > 1.3 * s2[0]
    for model in ("odometry+boundary-fix", "rssi"):
        s = [_sigma(runs[model], t) for t in (30.0, 60.0, 90.0, 120.0)]
        assert max(s) < 0.06 and max(s) < 0.5 * s2[2], model  # bounded, far below Type II
    s = [_sigma(runs["rssi"], t) for t in (60.0, 90.0, 120.0)]
    assert max(s) < 1.1 * min(s)  # RSSI: stationary once converged (Lemma 1)


def test_straight_steps_have_length_v_dt():
    d = dm.from_shapes((100.0, 100.0))
    rng = np.random.default_rng(0)
    start = rng.uniform(45, 55, size=(500, 2))
    swarm = SwarmConfig(robots=500, duration_s=2.0, turn_probability=0.0, motion_noise_var_m2_per_s=0.0,
                        sensing_radius_m=0.0, start="given", start_positions_m=tuple(map(tuple, start)),
                        collision_resolution_m=0.25)
    loc = LocalizationConfig(model="exact")
    world = World.build(d, swarm)
    state = init_state(world, swarm, loc, rng)
    h0 = state.heading.copy()
    for _ in range(10):
        prev = state.true_xy.copy()
        state = step(state, world, swarm, loc, rng)
        np.testing.assert_allclose(np.linalg.norm(state.true_xy - prev, axis=1), 0.2 * 0.2, rtol=1e-12)
    np.testing.assert_array_equal(state.heading, h0)


def test_heading_change_rate_matches_p_th():
    d = dm.from_shapes((100.0, 100.0))
    rng = np.random.default_rng(1)
    start = rng.uniform(45, 55, size=(2000, 2))
    p = 0.2
    swarm = SwarmConfig(robots=2000, duration_s=4.0, turn_probability=p, sensing_radius_m=0.0,
                        start="given", start_positions_m=tuple(map(tuple, start)), collision_resolution_m=0.25)
    loc = LocalizationConfig(model="exact")
    world = World.build(d, swarm)
    state = init_state(world, swarm, loc, rng)
    changes = 0
    for _ in range(20):
        h = state.heading.copy()
        state = step(state, world, swarm, loc, rng)
        changes += int(np.sum(state.heading != h))
    rate = changes / (2000 * 20)
    assert abs(rate - p) < 4 * np.sqrt(p * (1 - p) / 40000)


def test_crowding_never_stalls():
    swarm = SwarmConfig(robots=600, duration_s=2.0, start="uniform")
    d = dm.from_shapes((1.0, 1.0))
    state = _run_steps(d, swarm, LocalizationConfig(), 9, lambda s: None)
    assert state.waited > 0 and d.is_free(state.true_xy).all()


def test_start_near_one_wall():
    swarm = SwarmConfig(robots=50, duration_s=0.2, start="wall", start_wall="bottom", start_band_m=0.1)
    world = World.build(dm.builtin("one-obstacle"), swarm)
    state = init_state(world, swarm, LocalizationConfig(), np.random.default_rng(0))
    assert np.all(state.true_xy[:, 1] <= 0.1)


@pytest.mark.parametrize("tx, match", [
    ([(1.0, 1.0), (3.0, -1.0)], r"transmitters\[0\]"),
    ([(-0.5, 1.0), (2.5, 1.0)], "Lemma 1"),
    ([(-0.5, -0.5)], "at least two"),
])
def test_rssi_layouts_refused(tx, match):
    from swarmmap.scenario import parse_scenario

    with pytest.raises(ScenarioError, match=match):
        parse_scenario({"domain": {"builtin": "empty", "transmitters": [{"position_m": list(p)} for p in tx]},
                        "localization": {"model": "rssi"}})


def test_poselog_validation():
    good = dict(robot=[0, 1], t=[0.0, 0.0], x=[0.1, 0.2], y=[0.1, 0.2], cxx=[1e-4, 1e-4], cxy=[0.0, 0.0],
                cyy=[1e-4, 1e-4])
    PoseLog.from_arrays(**good).validate()
    with pytest.raises(LogFormatError, match="'x' row 1"):
        PoseLog.from_arrays(**{**good, "x": [0.1, np.nan]}).validate()
    with pytest.raises(LogFormatError, match="positive definite"):
        PoseLog.from_arrays(**{**good, "cxy": [0.0, 2e-4]}).validate()
    with pytest.raises(LogFormatError, match="without cyy; expected all three or none"):
        PoseLog.from_arrays(**{k: v for k, v in good.items() if k != "cyy"}).validate()
    with pytest.raises(LogFormatError, match="'y' is missing"):
        PoseLog.from_arrays(**{k: v for k, v in good.items() if k != "y"}).validate()


def test_summary_of_a_run_and_of_a_log_without_truth():
    d = dm.builtin("one-obstacle")
    sim = simulate(d, SwarmConfig(robots=20, duration_s=10.0), LocalizationConfig(), rng=4)
    s = sim.summary()
    assert s["robots"] == 20 and s["samples"] == len(sim.log) == 20 * 26 and s["duration_s"] == 10.0
    err = np.linalg.norm(sim.log.errors(), axis=1)
    assert s["mean_error_m"] == pytest.approx(err.mean()) and s["max_error_m"] == err.max()
    bare = type(sim)(PoseLog({k: v for k, v in sim.log.columns.items() if not k.startswith("true_")}),
                     sim.final_state, sim.steps, sim.dt_s, sim.wall_s)
    assert "mean_error_m" not in bare.summary() and bare.summary()["final_mean_sigma_m"] == s["final_mean_sigma_m"]


def test_poselog_without_truth_round_trips_through_parquet(tmp_path):
    log = PoseLog.from_arrays(robot=[0, 1], t=[0.0, 0.4], x=[0.1, 0.2], y=[0.1, 0.2], cxx=[1e-4, 1e-4],
                              cxy=[0.0, 0.0], cyy=[1e-4, 1e-4])
    back = read_parquet(write_parquet(tmp_path / "p.parquet", log))
    assert not back.has_truth and sorted(back.columns) == sorted(log.columns)
    np.testing.assert_array_equal(back.means, log.means)
    with pytest.raises(KeyError):
        back.errors()


@pytest.mark.parametrize("model, stream", [("odometry", "numpy"), ("rssi", "numpy"), ("odometry", "counter"),
                                           ("odometry+boundary-fix", "counter"), ("rssi", "counter"),
                                           ("exact", "counter")])
def test_the_poselog_is_the_same_at_any_thread_count(tmp_path, model, stream):
    """The parallel motion and estimator kernels give the serial loop's bytes (issue 21), with
    either random stream; 240 robots, so that two threads do run them, a fifth of them lost on
    the way."""
    import numba

    from swarmmap.cli import main
    from swarmmap.sim.swarm import PARALLEL_MIN_ROBOTS

    assert 240 >= PARALLEL_MIN_ROBOTS

    (tmp_path / "s.toml").write_text(f'name = "t"\nseed = 3\n[domain]\nbuiltin = "two-obstacles"\n[swarm]\n'
                                     f'robots = 240\nduration_s = 40.0\nstart = "wall"\nloss_fraction = 0.2\n'
                                     f'random_stream = "{stream}"\n[localization]\nmodel = "{model}"\n')
    paths = []
    for threads in (1, 2):
        out = tmp_path / f"t{threads}"
        assert main(["-q", "--threads", str(threads), "simulate", str(tmp_path / "s.toml"), "--out", str(out)]) == 0
        paths.append(out / "poses.parquet")
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    assert paths[0].read_bytes() == paths[1].read_bytes()


@pytest.mark.parametrize("model, avoidance", [("odometry+boundary-fix", "random"), ("rssi", "random"),
                                              ("odometry", "reflect")])
def test_a_counter_stream_does_not_depend_on_the_storage_order(model, avoidance):
    """Each robot's draws are hashed from its id (and a reflection mirrors about the nearest
    robot), so storing the robots in another order gives each robot the same step: here 400
    robots crowded in the 2 m square, where many retry."""
    d = dm.builtin("four-obstacles")
    swarm = SwarmConfig(robots=400, duration_s=4.0, start="uniform", random_stream="counter", avoidance=avoidance)
    loc = LocalizationConfig(model=model)
    world = World.build(d, swarm)
    a = init_state(world, swarm, loc, np.random.default_rng(5))
    p = np.random.default_rng(6).permutation(swarm.robots)
    b = replace(a, robot=a.robot[p], true_xy=a.true_xy[p], heading=a.heading[p], mean=a.mean[p], cov=a.cov[p],
                active=a.active[p], lost_at_s=a.lost_at_s[p])
    waited = 0
    for _ in range(10):
        a, b = step(a, world, swarm, loc, None), step(b, world, swarm, loc, None)
        waited += a.waited
        assert a.waited == b.waited
        for name in ("true_xy", "heading", "mean", "cov"):
            np.testing.assert_array_equal(getattr(a, name)[b.robot], getattr(b, name))
    assert waited > 0  # the retries were exercised


def test_the_streams_give_the_same_statistics():
    """NumPy's stream and a counter-based one are two samples of one model: over 20 seeds the
    mean final position error and the mean squared displacement of 150 robots that crowd the
    2 m square (so that avoidance shapes their walks) agree within four standard errors."""
    d = dm.builtin("two-obstacles")
    out = {}
    for stream in ("numpy", "counter"):
        swarm = SwarmConfig(robots=150, duration_s=20.0, start="uniform", random_stream=stream)
        errs, msd = [], []
        for seed in range(20):
            log = simulate(d, swarm, LocalizationConfig(model="odometry"), rng=seed).log
            first, last = log["t"] == 0.0, log["t"] == log["t"].max()
            errs.append(float(np.linalg.norm(log.errors()[last], axis=1).mean()))
            start = np.column_stack([log["true_x"][first], log["true_y"][first]])
            end = np.column_stack([log["true_x"][last], log["true_y"][last]])
            msd.append(float(np.mean(np.sum((end - start) ** 2, axis=1))))
        out[stream] = np.array(errs), np.array(msd)
    for k in range(2):
        a, b = out["numpy"][k], out["counter"][k]
        se = np.sqrt(a.var(ddof=1) / a.size + b.var(ddof=1) / b.size)
        assert abs(a.mean() - b.mean()) < 4 * se


def test_a_frame_holds_the_live_robots_in_id_order():
    """The recorded rows against a sort of the ids: robots lost before t or inactive are left out."""
    from swarmmap.sim.swarm import _frame

    d = dm.builtin("two-obstacles")
    swarm = SwarmConfig(robots=300, duration_s=10.0, start="uniform", loss_fraction=0.3)
    loc = LocalizationConfig()
    world = World.build(d, swarm)
    rng = np.random.default_rng(2)
    state = sort_by_cell(init_state(world, swarm, loc, rng), world)
    for _ in range(20):
        state = step(state, world, swarm, loc, rng)
    state = replace(state, active=state.active & (rng.random(300) > 0.1))
    live = np.flatnonzero(state.active & (state.lost_at_s > state.t_s))
    live = live[np.argsort(state.robot[live])]
    assert 0 < live.size < 300
    frame = _frame(state)
    np.testing.assert_array_equal(frame["robot"], state.robot[live])
    np.testing.assert_array_equal(frame["t"], np.full(live.size, state.t_s))
    for name, col in (("x", state.mean[live, 0]), ("y", state.mean[live, 1]), ("cxx", state.cov[live, 0, 0]),
                      ("cxy", state.cov[live, 0, 1]), ("cyy", state.cov[live, 1, 1]),
                      ("true_x", state.true_xy[live, 0]), ("true_y", state.true_xy[live, 1])):
        np.testing.assert_array_equal(frame[name], col)


@pytest.mark.parametrize("model, avoidance", [("odometry", "random"), ("exact", "random"), ("odometry", "reflect")])
def test_a_counter_stream_does_not_depend_on_the_cell_size(model, avoidance):
    """The cell list only finds neighbours: with a counter stream, cells of a quarter of the side
    give the same steps (with NumPy's stream the cell-list order deals out the avoidance pool)."""
    d = dm.builtin("four-obstacles")
    swarm = SwarmConfig(robots=400, duration_s=4.0, start="uniform", random_stream="counter", avoidance=avoidance)
    loc = LocalizationConfig(model=model)
    world = World.build(d, swarm)
    small = replace(world, cell_m=world.cell_m / 4, ncx=4 * world.ncx, ncy=4 * world.ncy)
    a = b = init_state(world, swarm, loc, np.random.default_rng(5))
    for _ in range(10):
        a, b = step(a, world, swarm, loc, None), step(b, small, swarm, loc, None)
        for name in ("true_xy", "heading", "mean", "cov"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_small_swarms_step_on_one_thread_and_restore_the_count(monkeypatch):
    """Below PARALLEL_MIN_ROBOTS the loop runs on one thread (shared cores made idle OpenMP threads
    spin), and the caller's thread count comes back, also after an error."""
    import numba

    from swarmmap.sim import swarm as sw

    seen = []
    real_step = sw.step
    monkeypatch.setattr(sw, "step", lambda *a, **k: (seen.append(numba.get_num_threads()), real_step(*a, **k))[1])
    numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
    before = numba.get_num_threads()
    d = dm.builtin("two-obstacles")
    simulate(d, SwarmConfig(robots=20, duration_s=1.0), LocalizationConfig(), rng=0)
    assert set(seen) == {1} and numba.get_num_threads() == before
    monkeypatch.setattr(sw, "step", lambda *a, **k: (_ for _ in ()).throw(RuntimeError("boom")))
    with pytest.raises(RuntimeError, match="boom"):
        simulate(d, SwarmConfig(robots=20, duration_s=1.0), LocalizationConfig(), rng=0)
    assert numba.get_num_threads() == before
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
