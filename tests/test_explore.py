"""Exploration by Lévy walks with lidar and consensus sharing."""
import numpy as np
import pytest
from scipy import stats

from swarmmap import domains as dm
from swarmmap.explore import CommunicationConfig, ExplorationConfig, explore
from swarmmap.explore.levy import levy_steps
from swarmmap.explore.occupancy import OccupancyConfig
from swarmmap.explore.lidar import LidarConfig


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


def test_cli_explore_writes_the_run_and_counts_the_obstacles(tmp_path, capsys):
    import json

    import pyarrow.parquet as pq

    from swarmmap.cli import main

    out = tmp_path / "ex"
    assert main(["-q", "explore", "explore-demo", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    e = s["explore"]
    assert (e["betti0"], e["betti1"]) == (s["truth"]["betti0"], s["truth"]["betti1"]) == (1, 4)
    assert e["coverage_union_final"] >= e["coverage_final"] > 0.9 and e["consensus_spread"] < 0.01
    t = pq.read_table(out / "metrics.parquet")
    assert t.num_rows == 6 * (1 + 90) and set(t.column_names) >= {"t_s", "robot", "coverage", "entropy_bits",
                                                                        "misclassified", "coverage_union"}
    wrong = t.column("misclassified").to_numpy().reshape(-1, 6)
    assert wrong[-1].mean() == pytest.approx(e["misclassified_fixed_threshold"]) and wrong[-1].max() < wrong[5].min()
    with np.load(out / "maps.npz") as z:
        assert z["p_occupied"].shape == (6, 40, 40) and z["observed"].any()
    from swarmmap.io.rosmap import read_ros_map_domain

    assert read_ros_map_domain(out / "map.yaml").size_m == pytest.approx((2.0, 2.0))
    for fig in ("swarm", "maps", "coverage_entropy", "consensus", "barcode"):
        assert (out / "figures" / f"{fig}.png").is_file()


@pytest.mark.parametrize("line, key", [
    ("[lidar]\nspan_rad = 0.0", "lidar.span_rad"), ("[lidar]\nrange_max_m = -1.0", "lidar.range_max_m"),
    ("[communication]\nbroadcast_range_m = -1.0", "communication.broadcast_range_m"),
    ('[exploration]\nstrategy = "spiral"', "exploration.strategy"),
    ("[exploration]\nfrontier_beta = -1.0", "exploration.frontier_beta"),
    ("[exploration]\nfrontier_size_weight = -0.5", "exploration.frontier_size_weight"),
    ("[communication]\nexchange_every_s = 0.0", "communication.exchange_every_s"),
])
def test_bad_explore_scenarios_name_the_key(tmp_path, capsys, line, key):
    from swarmmap.cli import main

    text = '[domain]\nbuiltin = "empty"\n' + line + "\n"
    if not line.startswith("[exploration]"):
        text += "[exploration]\nrobots = 2\n"
    (tmp_path / "e.toml").write_text(text)
    assert main(["scenario", "check", str(tmp_path / "e.toml")]) == 2
    err = capsys.readouterr().err
    assert key in err and err.count("\n") == 1


def test_a_broadcast_range_beyond_the_domain_is_allowed(tmp_path):
    from swarmmap.scenario import load_any_scenario

    (tmp_path / "e.toml").write_text('[domain]\nbuiltin = "empty"\n[exploration]\nrobots = 2\n'
                                     '[communication]\nbroadcast_range_m = 100.0\n')
    assert load_any_scenario(tmp_path / "e.toml").communication.broadcast_range_m == 100.0


def test_misclassified_fraction_is_counted_against_the_truth(run):
    d, r = run
    m = r.maps[1]
    p, obs = m.occupancy()
    free = ~d.rasterize(m.grid)
    assert r.misclassified[-1, 1] == pytest.approx(np.mean((p[obs] >= r.threshold) == free[obs]))
    assert r.threshold == 0.8 and np.all((r.misclassified >= 0) & (r.misclassified <= 1))


def test_frames_and_the_animation(tmp_path):
    from swarmmap import viz

    d = dm.builtin("one-obstacle")
    r = explore(d, exploration=ExplorationConfig(robots=3, duration_s=4.0), rng=2, frames=5)
    assert len(r.frames) == 5 and r.frames[0][0] == 0.0 and r.frames[-1][0] == pytest.approx(4.0)
    t, xy, img = r.frames[-1]
    np.testing.assert_array_equal(xy, r.poses[:, :2])
    p, obs = r.maps[0].occupancy()
    np.testing.assert_array_equal(img == 255, ~obs)
    np.testing.assert_allclose(img[obs] / 254.0, 1 - p[obs], atol=0.5 / 254)
    lidar = LidarConfig()
    assert len(r.frame_scans) == 5  # each frame keeps every robot's last scan
    for (t, xy, _), (ts, poses, ranges) in zip(r.frames, r.frame_scans):
        assert t - 1.0 / lidar.rate_hz < ts <= t and poses.shape == (3, 3) and ranges.shape == (3, lidar.beams)
        assert ranges.dtype == np.float32 and (ranges >= 0).all() and (ranges <= lidar.range_max_m).all()
        if ts == t:
            np.testing.assert_array_equal(poses[:, :2], xy)
    fig, anim = viz.animate_exploration(r, d)
    viz.save_gif(anim, tmp_path / "e.gif")
    assert (tmp_path / "e.gif").stat().st_size > 1000


def test_nearest_frontier_on_a_hand_made_map():
    from swarmmap.explore.frontier import frontier_cells, nearest_frontier

    obs = np.zeros((20, 20), bool)
    obs[5:15, 2:18] = True  # a known band, walled left and right, unknown above and below
    p = np.where(obs, 0.01, 0.5)
    p[5:15, 2] = p[5:15, 17] = 1.0
    fr = frontier_cells(p, obs, free_below=0.5)
    assert fr[5, 4] and fr[14, 9] and not fr[9, 4] and not fr[5, 2]
    path = nearest_frontier(p, obs, (9, 4), free_below=0.5, inflate=0)
    assert tuple(path[0]) == (9, 4) and tuple(path[-1])[0] == 5 and len(path) == 5  # 4 steps up to row 5
    p[6, :] = 1.0  # a wall below the top frontier: the bottom one is nearest now
    path = nearest_frontier(p, obs, (9, 4), free_below=0.5, inflate=0)
    assert tuple(path[-1])[0] == 14 and len(path) == 6
    # everything known: no frontier, an empty path
    assert len(nearest_frontier(np.full((20, 20), 0.01), np.ones((20, 20), bool), (9, 4), free_below=0.5)) == 0


@pytest.mark.parametrize("model", ["thesis", "log-odds"])
def test_frontier_exploration_of_a_closed_room_observes_every_cell(model):
    d = dm.builtin("two-obstacles")
    for seed in (1, 2):
        r = explore(d, exploration=ExplorationConfig(robots=1, duration_s=90.0, strategy="frontier", speed_mps=0.3),
                    lidar=LidarConfig(range_max_m=0.6), occupancy=OccupancyConfig(model=model), rng=seed)
        assert r.coverage_union[-1] == 1.0


@pytest.mark.parametrize("strategy", ["frontier-nearest", "frontier-coordinated", "frontier-cost"])
def test_frontier_robots_give_up_frontiers_they_reach_and_cannot_resolve(strategy):
    """A block whose faces lie 0.07 m into 0.1 m cells: beams grazing a face read the cell holding
    it free, beams towards the block end in that cell, so the cells behind the face are never seen
    and the free cells beside them stay frontiers. A robot that reaches such a frontier gives it up
    instead of driving between it and its neighbour for the rest of the run."""
    d = dm.from_shapes((4.0, 3.0), obstacles=[[(1.37, 1.07), (2.67, 1.07), (2.67, 1.97), (1.37, 1.97)]])
    for seed in (1, 2):
        # explore_lite's cost returns to the long frontier round the block until every part is given up
        cost = strategy == "frontier-cost"
        r = explore(d, exploration=ExplorationConfig(robots=1, duration_s=200.0 if cost else 120.0,
                                                     strategy=strategy, speed_mps=0.3),
                    lidar=LidarConfig(range_max_m=1.0), occupancy=OccupancyConfig(resolution_m=0.1), rng=seed)
        # (before, 0.36-0.55). With seed 1 the cost's robot ends pressed against the block's top face,
        # whose cells read free: each path along them bumps, and three bumps give each goal up
        assert r.coverage_union[-1] >= (0.98 if cost else 1.0)


def test_a_robot_with_no_frontier_left_stands_still():
    d = dm.from_shapes((1.0, 1.0))  # the 2 m lidar sees all of it at once: no frontier after the first scan
    r = explore(d, exploration=ExplorationConfig(robots=2, duration_s=10.0, strategy="frontier"), rng=4, frames=5)
    assert r.coverage_union[-1] == 1.0
    assert all(np.array_equal(r.frames[1][1], xy) for _, xy, _ in r.frames[1:])


def test_mi_levy_explores_faster_than_levy_early():
    d = dm.builtin("cave-16m")
    cov = {s: np.mean([explore(d, exploration=ExplorationConfig(robots=5, duration_s=60.0, strategy=s), rng=k)
                       .coverage_union[-1] for k in (1, 2, 3)]) for s in ("levy", "mi-levy")}
    assert cov["mi-levy"] > cov["levy"]
