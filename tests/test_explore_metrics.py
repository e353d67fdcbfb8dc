"""What an exploration measures beyond coverage (issue 39): path lengths, bytes exchanged and map
accuracy, against hand counts and direct computations."""
import numpy as np
import pytest

from swarmmap import domains as dm
from swarmmap.explore import ExplorationConfig, explore
from swarmmap.explore.config import CommunicationConfig
from swarmmap.explore.consensus import exchange
from swarmmap.explore.lidar import LidarConfig
from swarmmap.explore.occupancy import OccupancyConfig, OccupancyMap
from swarmmap.explore.run import exchange_bytes
from swarmmap.explore.summary import assess, exploration_summary, map_accuracy, union_map
from swarmmap.grid import GridGeometry


def test_exchange_bytes_against_a_hand_count():
    """Two maps of 4-cell tiles: a holds tiles (0, 0) and (0, 1), b holds (0, 0). The lists: 3 tiles
    of 12 B; both tiles differ, so each robot sends 2 tiles of 4 + 16 * 4 + 2 B."""
    grid = GridGeometry((0.0, 0.0), (0.1, 0.1), (4, 8))
    cfg = OccupancyConfig(resolution_m=0.1, tile_cells=4)
    a, b = OccupancyMap(grid, cfg), OccupancyMap(grid, cfg)
    a.tile(0, 0).touch(), a.tile(0, 1).touch(), b.tile(0, 0).touch()
    listed = len(a.tiles) + len(b.tiles)
    averaged = exchange(a, b)
    assert (listed, averaged) == (3, 2)
    assert exchange_bytes(listed, averaged, 4) == 3 * 12 + 2 * 2 * (4 + 64 + 2) == 316
    assert exchange(a, b) == 0 and exchange_bytes(4, 0, 4) == 48  # now they agree: the lists only


def test_map_accuracy_against_a_direct_count():
    truth = np.zeros((4, 5), bool)
    truth[1, 1:4] = True  # 3 occupied cells
    occupied = np.zeros((4, 5), bool)
    occupied[1, 1:3] = True  # 2 of them found
    occupied[3, 0] = True  # 1 free cell called occupied
    observed = np.ones((4, 5), bool)
    observed[0, :] = False  # 15 observed cells: 3 occupied, 12 free
    acc = map_accuracy(occupied, observed, truth)
    assert acc["balanced_accuracy"] == pytest.approx((2 / 3 + 11 / 12) / 2)
    assert acc["iou_occupied"] == pytest.approx(2 / 4)
    occupied[0, 0] = True  # unobserved cells do not count
    assert map_accuracy(occupied, observed, truth) == acc


@pytest.fixture(scope="module")
def pair():
    d = dm.builtin("two-obstacles")
    cfg = ExplorationConfig(robots=3, duration_s=30.0, speed_mps=0.3)
    return d, cfg, explore(d, exploration=cfg, lidar=LidarConfig(beams=36), occupancy=OccupancyConfig(resolution_m=0.05),
                           communication=CommunicationConfig(broadcast_range_m=3.0), rng=5)


def test_path_lengths_and_bytes_grow_as_the_robots_move_and_talk(pair):
    d, cfg, r = pair
    step_max = cfg.speed_mps * np.diff(r.times_s)[:, None]
    assert r.path_m.shape == r.coverage.shape and (np.diff(r.path_m, axis=0) <= step_max + 1e-12).all()
    assert (np.diff(r.path_m, axis=0) >= 0).all() and (r.path_m[-1] > 0).all()
    assert r.exchanges > 0 and (np.diff(r.bytes_exchanged) >= 0).all() and r.bytes_exchanged[-1] > 0
    assert r.bytes_exchanged[-1] >= 12 * 2 * r.exchanges  # every exchange sends the two lists at least
    quiet = explore(d, exploration=cfg, lidar=LidarConfig(beams=36), occupancy=OccupancyConfig(resolution_m=0.05),
                    communication=CommunicationConfig(broadcast_range_m=0.0), rng=5)
    assert quiet.exchanges == 0 and (quiet.bytes_exchanged == 0).all()


def test_the_summary_reports_the_metrics(pair):
    d, cfg, r = pair
    s = exploration_summary(r, assess(r, d), cfg, domain=d)
    assert s["path_m_max"] == pytest.approx(r.path_m[-1].max()) and s["path_m_mean"] <= s["path_m_max"]
    assert s["bytes_per_robot_s"] == pytest.approx(r.bytes_exchanged[-1] / 3 / r.times_s[-1])
    assert s["coverage_spread"] == pytest.approx(r.coverage[-1].max() - r.coverage[-1].min())
    p, obs = union_map(r)
    truth = d.rasterize(r.maps[0].grid)
    assert s["map_accuracy"]["union"] == map_accuracy(p >= r.threshold, obs, truth)
    assert obs.sum() >= max(m.occupancy()[1].sum() for m in r.maps)
    t99 = s["time_to_99pct_coverage_s"]
    assert t99 is None or t99 >= s["time_to_90pct_coverage_s"]


def test_overlap_against_a_hand_count():
    from swarmmap.explore.overlap import Overlap

    o = Overlap(2, (4, 6))
    win = np.full((2, 3, 3), -1.0)
    win[0, :, :2] = 0.5  # robot 0 touches 3 x 2 cells: rows 0-2, columns 0-1
    boxes = np.array([[0, 3, 0, 2], [0, 0, 0, 0]])  # robot 1 touches nothing
    o.add(win, [0, 0], [0, 0], boxes)
    assert o.share() == 0.0
    o.add(win, [0, 0], [0, 0], boxes)  # the same scan again: its own cells, no overlap
    assert (o.total, o.union) == (6, 6)
    win[1] = win[0]
    o.add(win, [0, 0], [0, 1], np.array([[0, 3, 0, 2], [0, 3, 1, 3]]))  # robot 1: columns 1-2, robot 0 saw 1
    assert (o.total, o.union) == (12, 9) and o.share() == pytest.approx(1 - 9 / 12)


def test_the_overlap_of_robots_that_never_exchange_equals_their_maps_overlap(pair):
    """Without exchanges a robot's map holds exactly its own observations: the recorded overlap is
    1 - |union of the maps' observed cells| / sum of their observed cells."""
    d, cfg, r = pair
    assert r.overlap.shape == r.times_s.shape and ((0 <= r.overlap) & (r.overlap <= 1 - 1 / 3 + 1e-12)).all()
    quiet = explore(d, exploration=cfg, lidar=LidarConfig(beams=36), occupancy=OccupancyConfig(resolution_m=0.05),
                    communication=CommunicationConfig(broadcast_range_m=0.0), rng=5)
    obs = np.array([m.occupancy()[1] for m in quiet.maps])
    assert quiet.overlap[-1] == pytest.approx(1 - obs.any(axis=0).sum() / obs.sum()) and quiet.overlap[-1] > 0
