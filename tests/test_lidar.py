"""The lidar against a brute-force sampler along each beam."""
import math

import numpy as np
import pytest

from swarmmap.grid import GridGeometry
from swarmmap.explore.lidar import LidarConfig, scan


def _brute(occ, grid, x, y, angle, s_max, step=1e-4):
    """March along the beam in 0.1 mm steps; the first sample in an occupied cell or off the grid."""
    t = np.arange(0.0, s_max, step)
    pts = np.column_stack([x + t * math.cos(angle), y + t * math.sin(angle)])
    iy, ix, inside = grid.to_index(pts, outside="mask")
    hit = ~inside | occ[iy, ix]
    return float(t[np.argmax(hit)]) if hit.any() else s_max


def test_rays_match_a_brute_force_march(rng):
    grid = GridGeometry.covering((0.0, 0.0), (2.0, 1.5), 0.05)
    occ = rng.random(grid.shape) < 0.08
    cfg = LidarConfig(beams=24, range_max_m=1.2, range_std_m=0.0, see_robots=False)
    free = np.argwhere(~occ)
    poses = []
    for iy, ix in free[rng.choice(len(free), 25, replace=False)]:
        x, y = grid.to_world(iy, ix) + rng.uniform(-0.02, 0.02, 2)
        poses.append((x, y, rng.uniform(-np.pi, np.pi)))
    poses = np.array(poses)
    got = scan(occ, grid, poses, cfg)
    for i, (x, y, th) in enumerate(poses):
        for a, angle in enumerate(cfg.angles()):
            assert got[i, a] == pytest.approx(_brute(occ, grid, x, y, th + angle, 1.2), abs=1.5e-4)


def test_robots_occlude_as_discs_and_noise_is_seeded():
    grid = GridGeometry.covering((0.0, 0.0), (4.0, 4.0), 0.1)
    occ = np.zeros(grid.shape, bool)
    cfg = LidarConfig(beams=4, range_max_m=2.0, range_std_m=0.0, robot_radius_m=0.1)
    # beams at 0, 90, 180, 270 degrees (all round, from -pi); another robot 1 m to the east
    r = scan(occ, grid, [(2.0, 2.0, 0.0)], cfg, others=np.array([[2.0, 2.0], [3.0, 2.0]]))
    east = int(np.argmin(np.abs(cfg.angles())))
    assert r[0, east] == pytest.approx(0.9)  # the disc's near edge
    assert np.sum(r[0] == 2.0) == 3  # the other beams meet nothing within 2 m: no-returns
    hidden = scan(occ, grid, [(2.0, 2.0, 0.0)], LidarConfig(beams=4, range_std_m=0.0, see_robots=False),
                  others=np.array([[3.0, 2.0]]))
    assert hidden[0, east] == 2.0
    noisy = LidarConfig(beams=16, range_max_m=3.0, range_std_m=0.02)
    a = scan(occ, grid, [(0.5, 2.0, 0.3)], noisy, rng=4)
    b = scan(occ, grid, [(0.5, 2.0, 0.3)], noisy, rng=4)
    np.testing.assert_array_equal(a, b)
    assert ((a >= 0) & (a <= 3.0)).all() and (a == 3.0).any()


def test_beam_angles():
    np.testing.assert_allclose(LidarConfig(beams=4).angles(), [-np.pi, -np.pi / 2, 0.0, np.pi / 2])
    np.testing.assert_allclose(LidarConfig(beams=3, span_rad=np.pi).angles(), [-np.pi / 2, 0.0, np.pi / 2])
