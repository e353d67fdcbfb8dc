import math

import numpy as np
import pytest

from swarmmap.maps import metric, segment
from swarmmap.grid import GridGeometry
from swarmmap.io import rosmap


def test_misclassification_closed_form():
    a = np.zeros((10, 10), bool)
    b = a.copy()
    b[:2, :3] = True
    assert metric.misclassification(a, b) == 0.06


@pytest.mark.parametrize("n", [1, 3, 10])
def test_bound_6_27_holds_for_the_evidence_grid(n):
    """Theorem 6: a free cell visited by |P_i| samples of spread sigma <= sigma_max has p_f above the bound.
    Checked on the eq. 6.3 score of n samples at the cell's centre (their p_ijk is the cell's Gaussian mass)."""
    from swarmmap.maps import evidence
    from swarmmap.poselog import PoseLog

    grid = GridGeometry.covering((0.0, 0.0), (0.2, 0.2), 0.02)
    sigma = 0.015
    centre = grid.to_world(5, 5)
    log = PoseLog.from_arrays(robot=np.arange(n), t=np.zeros(n), x=np.full(n, centre[0]), y=np.full(n, centre[1]),
                              cxx=np.full(n, sigma ** 2), cxy=np.zeros(n), cyy=np.full(n, sigma ** 2))
    ev = evidence.free_probability(log, grid, score="mean-above-rho", rho=0.05, filter_size=1)
    mass = math.erf(0.01 / (math.sqrt(2) * sigma)) ** 2
    assert ev.p_free[5, 5] == pytest.approx(mass, rel=1e-9) and ev.count[5, 5] == n
    bound = metric.bound_6_27(0.02, 0.02, n)  # sigma_max = 0.02 m >= sigma
    assert 0.0 < bound < ev.p_free[5, 5]
    assert metric.bound_6_27(0.02, 0.02, n + 1) < bound  # more samples, a weaker bound
    assert math.isnan(metric.bound_6_27(0.02, 0.02, 0))


def test_ros_export_reloads_through_the_domain_loader(tmp_path, rng):
    grid = GridGeometry.covering((0.0, 0.0), (2.0, 1.0), 0.05)
    occ = rng.random(grid.shape) < 0.3
    rosmap.write_ros_map(tmp_path / "map.yaml", grid, metric.occupancy_for_ros(occ))
    d = rosmap.read_ros_map_domain(tmp_path / "map.yaml")
    assert d.bounds_m == pytest.approx((0.0, 2.0, 0.0, 1.0))
    np.testing.assert_array_equal(d.bitmap[1], occ)


def test_segmentation_counts_and_boundaries():
    p = np.ones((20, 20))
    p[5:9, 5:9] = 0.0
    p[12:15, 2:6] = 0.0
    p[0:3, 15:18] = 0.0  # touches the wall: an obstacle, not a hole
    p[9, 9] = 0.0  # diagonal to the first block: a separate 4-connected obstacle
    seg = segment.segment_obstacles(p, 0.5)
    assert seg.n == 4 and seg.obstacles == 3
    assert seg.boundary[5:9, 5:9].sum() == 12  # the 4 x 4 block's ring
