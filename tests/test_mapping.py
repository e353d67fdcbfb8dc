"""The maps stage: make_maps on PoseLogs with and without truth, the score rule, the PoseLog checks."""
import numpy as np
import pytest

from swarmmap import domains as dm
from swarmmap.errors import LogFormatError
from swarmmap.grid import GridGeometry
from swarmmap.maps.stage import MappingConfig, check_log_in_grid, make_maps, resolve_score
from swarmmap.poselog import PoseLog
from swarmmap.sim import LocalizationConfig, SwarmConfig, simulate


@pytest.mark.parametrize("score, model, sigma, expected", [
    ("auto", "rssi", 0.008, "mean-above-rho"), ("auto", "rssi", 0.13, "mean-above-rho-relative"),
    ("auto", "odometry", 0.05, "sum"), ("auto", "exact", 0.5, "sum"), ("auto", None, 0.0, "sum"),
    ("auto", "odometry+boundary-fix", 0.012, "visits"), ("sum", "odometry+boundary-fix", 0.012, "sum"),
    ("sum", "rssi", 0.13, "sum"), ("mean-above-rho", "odometry", 0.13, "mean-above-rho")])
def test_score_auto_is_eq_6_3_for_rssi_visits_for_type_i_else_sum(score, model, sigma, expected):
    assert resolve_score(score, model, sigma_m=sigma, cell_m=0.1) == expected


@pytest.fixture(scope="module")
def one_obstacle_log():
    d = dm.builtin("one-obstacle")
    log = simulate(d, SwarmConfig(robots=50, duration_s=160.0), LocalizationConfig(model="odometry+boundary-fix"),
                   rng=11).log
    return d, log


def test_maps_of_a_log_without_truth_columns(one_obstacle_log):
    """A real robot's PoseLog has no true positions: the maps need none (the metric error needs the domain)."""
    d, log = one_obstacle_log
    bare = PoseLog({k: v for k, v in log.columns.items() if not k.startswith("true_")}).validate()
    assert not bare.has_truth
    grid = GridGeometry.covering(d.origin_m, d.size_m, 0.04)
    cfg = MappingConfig(resolution_m=0.04, methods=("topological", "metric"))
    maps = make_maps(bare, grid, cfg, localization_model="odometry+boundary-fix")
    full = make_maps(log, grid, cfg, localization_model="odometry+boundary-fix", truth=d.rasterize(grid))
    np.testing.assert_array_equal(maps.evidence.p_free, full.evidence.p_free)
    assert maps.persistence.betti(1) == 1 and "mae" not in maps.metric and full.metric["mae"] < 0.03
    s = maps.summary()
    assert "truth" not in s and s["roadmap"]["nodes"] == maps.roadmap.number_of_nodes()


def test_rssi_logs_are_scored_by_eq_6_3(one_obstacle_log):
    d, log = one_obstacle_log
    grid = GridGeometry.covering(d.origin_m, d.size_m, 0.04)
    maps = make_maps(log, grid, MappingConfig(resolution_m=0.04, methods=("metric",)), localization_model="rssi")
    assert maps.score == "mean-above-rho" and maps.summary()["evidence"]["score"] == "mean-above-rho"
    assert maps.roadmap is None and maps.metric is not None


def test_log_checks_count_samples_outside_the_grid():
    grid = GridGeometry.covering((0.0, 0.0), (1.0, 1.0), 0.1)
    x = np.linspace(0.05, 0.95, 100)
    x[:5] = 1.5  # 5 % outside: allowed at 5 %, refused at 4 %
    log = PoseLog.from_arrays(robot=np.zeros(100), t=np.arange(100.0), x=x, y=np.full(100, 0.5),
                              cxx=np.full(100, 1e-4), cxy=np.zeros(100), cyy=np.full(100, 1e-4))
    check_log_in_grid(log, grid, max_outside_fraction=0.05)
    with pytest.raises(LogFormatError, match="5 of its 100 samples"):
        check_log_in_grid(log, grid, max_outside_fraction=0.04)
