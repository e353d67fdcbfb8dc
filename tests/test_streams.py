"""The counter-based random streams of the simulator (swarmmap.sim.streams)."""
import numpy as np
import pytest
from scipy import stats

from swarmmap.errors import ParameterError
from swarmmap.sim import streams

KEY = np.uint64(0x1234_5678_9ABC_DEF0)


def _normals(key, step, robots, k):
    out = np.empty((robots, k))
    streams.fill_normals(key, step, np.arange(robots), out)
    return out


def test_uniforms_are_53_bit_grid_points_of_the_unit_interval():
    u = np.array([streams.uniform(KEY, 7, r, s) for r in range(2000) for s in range(10)])
    assert np.all((u >= 0.0) & (u < 1.0))
    np.testing.assert_array_equal(u * 2.0 ** 53, np.floor(u * 2.0 ** 53))
    assert stats.kstest(u, "uniform").pvalue > 1e-3
    assert np.unique(u).size == u.size


def test_normals_have_the_standard_normal_moments():
    z = _normals(KEY, 3, 200_000, 7)
    flat = z.ravel()
    n = flat.size
    assert abs(flat.mean()) < 5 / np.sqrt(n)
    assert abs(flat.var() - 1.0) < 5 * np.sqrt(2 / n)
    assert abs(stats.kurtosis(flat, fisher=False) - 3.0) < 5 * np.sqrt(24 / n)
    assert stats.kstest(flat[:200_000], "norm").pvalue > 1e-3


def test_draws_of_neighbouring_counters_are_uncorrelated():
    """Counters that differ in one field (robot, pair, component, step, key) give independent
    draws: every sample correlation within five of its standard errors."""
    a = _normals(KEY, 10, 100_000, 6)
    pairs = [(a[:-1, 0], a[1:, 0]),  # neighbouring robots
             (a[:, 0], a[:, 1]),  # the two normals of one pair
             (a[:, 1], a[:, 2]),  # neighbouring pairs
             (a[:, 0], _normals(KEY, 11, 100_000, 6)[:, 0]),  # the next step
             (a[:, 0], _normals(KEY + np.uint64(1), 10, 100_000, 6)[:, 0])]  # the next key
    for x, y in pairs:
        assert abs(np.corrcoef(x, y)[0, 1]) < 5 / np.sqrt(x.size)


def test_the_same_counter_gives_the_same_draw_in_any_order():
    a = _normals(KEY, 4, 1000, 5)
    rev = np.empty((1000, 5))
    streams.fill_normals(KEY, 4, np.arange(1000)[::-1].copy(), rev)
    np.testing.assert_array_equal(rev[::-1], a)
    assert not np.array_equal(_normals(np.uint64(1), 4, 1000, 5), a)


def test_keys_come_from_the_generator():
    a = streams.stream_keys(np.random.default_rng(9), 2)
    np.testing.assert_array_equal(a, streams.stream_keys(np.random.default_rng(9), 2))
    assert a.dtype == np.uint64 and a[0] != a[1]


@pytest.mark.parametrize("kw, field", [
    ({"robots": 2 ** 24 + 1}, "swarm.robots"), ({"steps": 2 ** 26 + 1}, "swarm.steps"),
    ({"uniforms": 2 ** 14 + 1}, "uniform draws"), ({"normals": 513}, "normal draws"),
])
def test_a_run_that_outgrows_the_counter_is_refused(kw, field):
    args = {"robots": 10, "steps": 10, "uniforms": 10, "normals": 10} | kw
    with pytest.raises(ParameterError, match=field):
        streams.check_capacity(**args)
    streams.check_capacity(**(args | {k: v - 1 for k, v in kw.items()}))
