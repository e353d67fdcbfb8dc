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


@pytest.mark.parametrize("density", [0.0, 0.002, 0.02, 0.2])
def test_jumping_free_squares_changes_no_range(density):
    """cast_rays across free squares (free_squares) against cell by cell: the same ranges to
    rounding, on open and cluttered rasters, rays that leave the grid and ones that reach s_max."""
    from swarmmap.explore.lidar import cast_rays, free_squares

    rng = np.random.default_rng(int(density * 1000) + 1)
    grid = GridGeometry.covering((0.0, 0.0), (6.0, 4.0), 0.02)
    occ = np.ascontiguousarray(rng.random(grid.shape) < density, dtype=np.uint8)
    occ[50:60, 100:180] = 1
    poses = np.column_stack([rng.uniform(0, 6, 300), rng.uniform(0, 4, 300), rng.uniform(-np.pi, np.pi, 300)])
    angles = np.linspace(-np.pi, np.pi, 90, endpoint=False)
    fast, plain = np.empty((300, 90)), np.empty((300, 90))
    others = rng.uniform(0, 4, (20, 2))
    for sq, out in ((free_squares(occ), fast), (np.zeros((0, 0), np.uint8), plain)):
        cast_rays(occ, sq, 0.0, 0.0, 0.02, 0.02, poses, angles, 2.5, others, 0.05, out)
    assert np.allclose(fast, plain, rtol=0, atol=1e-9)
    assert (plain < 2.5).any() and ((plain == 2.5).any() or density > 0.1)


def test_free_squares_are_free():
    from swarmmap.explore.lidar import free_squares

    occ = np.random.default_rng(3).random((40, 50)) < 0.05
    sq = free_squares(occ)
    for iy, ix in np.argwhere(sq >= 2)[::7]:
        h = int(sq[iy, ix]) - 1
        assert iy - h >= 0 and ix - h >= 0 and iy + h < 40 and ix + h < 50
        assert not occ[iy - h:iy + h + 1, ix - h:ix + h + 1].any()
    assert (sq[occ] == 0).all()
