"""Laser-log maps (swarmmap.maps.laser): the counting model, no-returns and unknown space."""
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from swarmmap.grid import GridGeometry
from swarmmap.io.scans import Scans
from swarmmap.maps.laser import LaserConfig, map_scans

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "studies"))
INTEL = Path(__file__).resolve().parents[2] / "shared" / "data" / "carmen_logs" / "intel-corrected.log.gz"


def _one_scan(x, y, theta, angles, ranges, range_max=10.0):
    inc = angles[1] - angles[0] if len(angles) > 1 else 0.0
    return Scans.from_rows([(0, 0.0, x, y, theta, angles[0], inc, range_max)], [np.asarray(ranges, float)])


def test_counting_model_against_a_hand_count():
    """Three beams east along y = 0.25 m from x = 0.05 m on 0.1 m cells: two end at 0.42 m (in cell
    4), one is a no-return (usable range 0.6 m, so it reaches x = 0.65 m, in cell 6). Cells 0-3 are
    passed by all three, cell 4 holds two hits and one pass, cells 5 and 6 one pass each."""
    rows = [(0, float(k), 0.05, 0.25, 0.0, 0.0, 0.0, 10.0) for k in range(3)]
    scans = Scans.from_rows(rows, [np.array([0.42]), np.array([0.42]), np.array([10.0])])
    m = map_scans(scans, config=LaserConfig(resolution_m=0.1, max_usable_range_m=0.6, margin_m=0.25))
    iy, ix = m.grid.to_index(np.array([[0.05 + 0.1 * c, 0.25] for c in range(7)]))
    assert m.hits[iy, ix].tolist() == [0, 0, 0, 0, 2, 0, 0]
    assert m.passes[iy, ix].tolist() == [3, 3, 3, 3, 1, 1, 1]
    assert m.p_occupied[iy[4], ix[4]] == pytest.approx(2 / 3)
    assert m.observed.sum() == 7 and m.hits.sum() == 2  # nothing else was touched: unknown


def test_one_scan_counts_a_cell_once_and_a_hit_wins():
    """Two beams of one scan (no-returns) pass the cell a third beam ends in: one hit, no pass."""
    scans = _one_scan(0.05, 0.05, 0.0, [0.0, 0.0, 0.0], [0.32, 10.0, 10.0])
    m = map_scans(scans, config=LaserConfig(resolution_m=0.1, max_usable_range_m=1.0))
    iy, ix = m.grid.to_index(np.array([[0.37, 0.05]]))  # the hit point's cell
    assert (m.hits[iy, ix], m.passes[iy, ix]) == (1, 0)


@pytest.mark.parametrize("model", ["counting", "log-odds"])
def test_a_no_return_clears_exactly_up_to_the_usable_range(model):
    scans = _one_scan(0.05, 0.05, 0.0, [0.0], [10.0])  # at range_max: a no-return
    cfg = LaserConfig(model=model, resolution_m=0.1, max_usable_range_m=1.0, margin_m=0.05)
    m = map_scans(scans, config=cfg)
    occupied, counts = m.census(cfg.fixed_threshold)
    seen = np.argwhere(m.observed)
    xs = m.grid.to_world(seen[:, 0], seen[:, 1]).reshape(-1, 2)[:, 0]
    assert counts["occupied_cells"] == 0
    assert xs.max() == pytest.approx(1.05) and xs.min() == pytest.approx(0.05) and len(xs) == 11  # cells 0-10
    assert counts["unknown_cells"] == counts["width"] * counts["height"] - 11


def _room_scans():
    """A 4 m x 3 m room (x 1-5 m, y 1-4 m) with 0.1 m walls and a 0.8 m doorway in its east wall,
    in an 8 m x 5 m box that is empty outside the room, scanned by a simulated 2.5 m lidar from
    poses along y = 2.5 m and back along y = 3.75 m, 0.15 m from the north wall (beams graze it). Beams that
    meet nothing within 2.5 m, through the doorway or across the room, are no-returns."""
    from swarmmap import domains as dm
    from swarmmap.explore.lidar import LidarConfig, scan

    walls = [[(1, 1), (5, 1), (5, 1.1), (1, 1.1)], [(1, 3.9), (5, 3.9), (5, 4), (1, 4)],
             [(1, 1), (1.1, 1), (1.1, 4), (1, 4)], [(4.9, 1), (5, 1), (5, 2.1), (4.9, 2.1)],
             [(4.9, 2.9), (5, 2.9), (5, 4), (4.9, 4)]]
    d = dm.from_shapes((8.0, 5.0), obstacles=walls)
    grid = GridGeometry.covering(d.origin_m, d.size_m, 0.01)
    cfg = LidarConfig(beams=360, range_max_m=2.5, range_std_m=0.0, see_robots=False)
    along = np.linspace(1.5, 4.5, 20)
    poses = np.column_stack([np.concatenate([along, along[::-1]]), np.repeat([2.5, 3.75], 20),
                             np.linspace(0, 2 * math.pi, 40)])
    ranges = scan(~d.is_free(grid.centres()), grid, poses, cfg)
    rows = [(0, float(k), *poses[k], cfg.angle_min, cfg.angle_increment, cfg.range_max_m) for k in range(len(poses))]
    return Scans.from_rows(rows, list(ranges)), d


def test_a_room_with_a_doorway_maps_to_the_room_within_one_cell():
    from scipy import ndimage

    scans, d = _room_scans()
    cfg = LaserConfig(resolution_m=0.1, max_usable_range_m=2.0)
    m = map_scans(scans, config=cfg)
    occupied, _ = m.census(cfg.fixed_threshold)
    truth = ~d.is_free(m.grid.centres())
    k = np.ones((3, 3), bool)
    assert occupied.any() and not (occupied & ~ndimage.binary_dilation(truth, structure=k)).any()  # within a cell
    hit_cells = np.zeros(m.grid.shape, bool)  # the wall cells some beam ended in
    for j in range(len(scans)):
        r = scans.ranges[j]
        a = scans["theta"][j] + scans.angles(j)
        h = r < 2.5
        iy, ix = m.grid.to_index(np.column_stack([scans["x"][j] + r[h] * np.cos(a[h]), scans["y"][j] + r[h] * np.sin(a[h])]))
        hit_cells[iy, ix] = True
    found = ndimage.binary_dilation(occupied, structure=k)
    assert (hit_cells & found).sum() >= 0.97 * hit_cells.sum()  # grazing beams did not erase the north wall
    north = hit_cells & (m.grid.centres()[..., 1] > 3.85)
    assert north.sum() > 20 and (north & found).sum() >= 0.97 * north.sum()
    # the no-returns through the doorway clear it, up to its frame: outside the room stays unknown
    x = m.grid.centres()[..., 0]
    door = m.grid.to_index(np.array([[4.95, 2.5]]))
    assert m.observed[door].all() and not occupied[door].any()
    assert not m.observed[x > 5.0 + 0.2].any()


def test_unbounded_no_returns_clear_through_the_doorway_up_to_the_usable_range():
    scans, _ = _room_scans()
    m = map_scans(scans, config=LaserConfig(resolution_m=0.1, max_usable_range_m=2.0, no_returns="usable"))
    x = m.grid.centres()[..., 0]
    assert not m.observed[x > 4.5 + 2.0 + 0.1].any()  # the poses reach x <= 4.5 m
    outside = m.grid.to_index(np.array([[5.6, 2.5]]))
    assert m.observed[outside].all() and m.p_occupied[outside].item() == 0.0
    assert not map_scans(scans, config=LaserConfig(resolution_m=0.1, max_usable_range_m=2.0,
                                                   no_returns="ignore")).observed[outside].any()


def test_a_no_return_clears_no_farther_than_the_nearest_hits_beside_it():
    """Beams in angle order: hits at 1 m and 3 m around two no-returns; a no-return with no hit on
    one side is bounded by the other; a scan without hits clears to the usable range."""
    from swarmmap.maps.laser import no_return_reach

    r = np.array([1.0, 10.0, 10.0, 3.0, 10.0])
    hit = r < 10.0
    assert no_return_reach(r, hit, 5.0)[~hit].tolist() == [1.0, 1.0, 3.0]
    assert no_return_reach(r, hit, 2.0)[~hit].tolist() == [1.0, 1.0, 2.0]
    assert no_return_reach(r, hit, 5.0, "usable")[~hit].tolist() == [5.0, 5.0, 5.0]
    assert no_return_reach(r, hit, 5.0, "ignore")[~hit].tolist() == [0.0, 0.0, 0.0]
    assert no_return_reach(np.full(3, 10.0), np.zeros(3, bool), 5.0).tolist() == [5.0, 5.0, 5.0]


@pytest.mark.skipif(not INTEL.is_file(), reason="../shared/data is absent")
def test_the_intel_map_against_an_independent_hit_miss_grid():
    """Every third scan of the Intel log: recall and precision of occupied cells at least 0.9 against
    the study's independent grid (0.1 m), unknown cells, no free cell beyond any scan's reach, and
    hardly any outside the building, where no-returns cleared to the usable range make thousands."""
    import laser_accuracy
    from swarmmap.io.logs import read_carmen

    full = read_carmen(INTEL).scans
    scans = Scans({k: v[::3] for k, v in full.columns.items()}, full.ranges[::3])
    cfg = LaserConfig()
    m = map_scans(scans, config=cfg)
    occupied, counts = m.census(cfg.fixed_threshold)
    ref = laser_accuracy.reference_occupied(scans, m.grid, m.usable_range_m, cap_m=m.range_cap_m)
    recall, precision = laser_accuracy.recall_precision(occupied, ref)
    assert recall >= 0.9 and precision >= 0.9, (recall, precision)
    assert counts["unknown_cells"] > 0.2 * counts["width"] * counts["height"]
    free = m.observed & ~occupied
    assert m.range_cap_m == m.usable_range_m
    assert laser_accuracy.beyond_usable(scans, m.grid, free, m.usable_range_m) == 0
    outside = (free & ~laser_accuracy.building(scans, m.grid, m.usable_range_m)[0]).sum()
    plain = map_scans(scans, config=LaserConfig(no_returns="usable"))
    plain_free = plain.observed & ~plain.census(cfg.fixed_threshold)[0]
    plain_outside = (plain_free & ~laser_accuracy.building(scans, plain.grid, plain.usable_range_m)[0]).sum()
    assert outside <= 0.002 * free.sum() and plain_outside > 0.1 * free.sum(), (outside, plain_outside)
