"""The counter-based random streams of the simulator (swarmmap.sim.streams)."""
import re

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


@pytest.mark.parametrize("change, field", [
    ({"robots": streams.MAX_ROBOTS + 1}, "swarm.robots"),
    ({"duration_s": 0.2 * (streams.MAX_STEPS + 1)}, "swarm.duration_s / swarm.dt_s"),
    ({"max_retries": streams.MAX_UNIFORMS - 1}, "swarm.max_retries"),
])
def test_a_run_that_outgrows_the_counter_is_refused(change, field):
    """One line naming the option, before anything is placed or drawn."""
    from swarmmap import domains as dm
    from swarmmap.sim import LocalizationConfig, SwarmConfig
    from swarmmap.sim.streams import check_counter_capacity

    swarm = SwarmConfig(random_stream="counter", **change)
    with pytest.raises(ParameterError, match=re.escape(field)):
        check_counter_capacity(swarm, LocalizationConfig(), dm.builtin("two-obstacles"))
    check_counter_capacity(SwarmConfig(random_stream="counter"), LocalizationConfig(), dm.builtin("two-obstacles"))
