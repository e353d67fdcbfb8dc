"""Exploration by Lévy walks with lidar and consensus sharing."""
import numpy as np
import pytest
from scipy import stats

from swarmmap import domain as dm
from swarmmap.explore import CommunicationConfig, ExplorationConfig, explore, levy_steps
from swarmmap.occupancy import OccupancyConfig
from swarmmap.sim.lidar import LidarConfig


def test_levy_step_lengths_follow_the_power_law():
    """Below the cap, P(L > l) = (l_min / l)^(alpha - 1): a Kolmogorov-Smirnov test against Pareto."""
    rng = np.random.default_rng(5)
    steps = levy_steps(20000, alpha=1.5, l_min=0.2, l_max=1e9, rng=rng)
    assert stats.kstest(steps, stats.pareto(b=0.5, scale=0.2).cdf).pvalue > 0.01
    capped = levy_steps(20000, alpha=1.5, l_min=0.2, l_max=5.0, rng=rng)
    assert capped.max() == 5.0 and np.mean(capped == 5.0) == pytest.approx((0.2 / 5.0) ** 0.5, abs=0.01)


@pytest.fixture(scope="module")
def run():
    d = dm.builtin("two-obstacles")
    cfg = ExplorationConfig(robots=4, duration_s=40.0, speed_mps=0.3)
    return d, explore(d, exploration=cfg, lidar=LidarConfig(beams=36), occupancy=OccupancyConfig(resolution_m=0.05),
                      communication=CommunicationConfig(broadcast_range_m=1.0), rng=3)


def test_coverage_never_decreases_and_the_union_covers_each(run):
    _, r = run
    assert np.all(np.diff(r.coverage, axis=0) >= 0) and np.all(np.diff(r.coverage_union) >= 0)
    assert np.all(r.coverage_union >= r.coverage.max(axis=1) - 1e-12)
    assert r.coverage_union[-1] > 0.5 and r.exchanges > 0
    assert r.entropy_bits[-1].max() < r.entropy_bits[0].max()  # the maps learn


def test_robots_stay_free_and_runs_repeat(run):
    d, r = run
    assert d.is_free(r.poses[:, :2]).all()
    again = explore(d, exploration=ExplorationConfig(robots=4, duration_s=40.0, speed_mps=0.3),
                    lidar=LidarConfig(beams=36), occupancy=OccupancyConfig(resolution_m=0.05),
                    communication=CommunicationConfig(broadcast_range_m=1.0), rng=3)
    np.testing.assert_array_equal(again.coverage, r.coverage)
    np.testing.assert_array_equal(again.maps[0].dense()[0], r.maps[0].dense()[0])


def test_the_maps_see_the_obstacles(run):
    """Cells the maps call occupied (observed, P >= 0.8, the thesis's threshold) lie on or next to the
    true obstacles and walls."""
    d, r = run
    p, obs = r.maps[0].occupancy()
    grid = r.maps[0].grid
    from scipy import ndimage

    near = ndimage.binary_dilation(np.pad(d.rasterize(grid), 1, constant_values=True), iterations=2)[1:-1, 1:-1]
    occupied = obs & (p >= 0.8)
    assert occupied.sum() > 20 and near[occupied].mean() > 0.95
