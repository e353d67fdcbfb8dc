"""Fast kernels against slow, obviously-correct references."""
import numpy as np
import pytest

from swarmmap import domains as dm
from swarmmap.sim import kernels
from swarmmap.sim.world import CollisionMap


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def _random_spd(rng, n, k, scale):
    a = rng.normal(size=(n, k, k)) * scale
    return a @ np.swapaxes(a, 1, 2) + np.eye(k) * scale ** 2


def test_odometry_ekf_matches_matrix_form(rng):
    n = 50
    mean = np.column_stack([rng.uniform(0, 2, (n, 2)), rng.uniform(-3, 3, n)])
    cov = _random_spd(rng, n, 3, 0.05)
    dist = rng.choice([0.0, 0.04], n)
    dphi = rng.normal(0, 0.5, n)
    heading = rng.uniform(-3, 3, n)
    true_xy = rng.uniform(0, 2, (n, 2))
    normals = rng.standard_normal((n, 7))
    q_xy, q_phi, sd, sp, sc, sf, fixd = 1e-5, 1e-6, 2e-3, 1e-2, 5e-2, 1e-2, 0.3
    m_fast, c_fast = mean.copy(), cov.copy()
    kernels.odometry_ekf_step(m_fast, c_fast, np.ones(n, bool), dist, dphi, heading, true_xy, normals,
                              (q_xy, q_phi, sd, sp, sc, sf, fixd, 0.0, 2.0, 0.0, 2.0), m_fast, c_fast)
    for i in range(n):
        d = dist[i] + sd * normals[i, 2]
        u_phi = dphi[i] + sp * normals[i, 3]
        phi = mean[i, 2] + u_phi
        x = mean[i] + [d * np.cos(phi), d * np.sin(phi), u_phi]
        F = np.array([[1, 0, -d * np.sin(phi)], [0, 1, d * np.cos(phi)], [0, 0, 1]])
        G = np.array([[np.cos(phi), -d * np.sin(phi)], [np.sin(phi), d * np.cos(phi)], [0, 1]])
        Q = np.diag([q_xy if dist[i] > 0 else 0.0] * 2 + [q_phi])
        P = F @ cov[i] @ F.T + G @ np.diag([sd ** 2, sp ** 2]) @ G.T + Q
        tx, ty = true_xy[i]
        fix = min(tx, 2 - tx, ty, 2 - ty) <= fixd
        H = np.array([[0, 0, 1.0]] + ([[1, 0, 0], [0, 1, 0]] if fix else []))
        z = np.array([heading[i] + sc * normals[i, 4]] + ([tx + sf * normals[i, 5], ty + sf * normals[i, 6]] if fix else []))
        R = np.diag([sc ** 2] + [sf ** 2] * (2 if fix else 0))
        innov = z - H @ x
        innov[0] = _wrap(innov[0])
        S = H @ P @ H.T + R
        K = P @ H.T @ np.linalg.inv(S)
        np.testing.assert_allclose(m_fast[i], x + K @ innov, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(c_fast[i], P - K @ S @ K.T, rtol=1e-8, atol=1e-14)


def test_rssi_ekf_matches_batch_form(rng):
    n = 30
    mean = np.column_stack([rng.uniform(0, 2, (n, 2)), rng.normal(0, 0.2, (n, 2))])
    cov = _random_spd(rng, n, 4, 0.03)
    tx = np.array([[-0.5, -0.5], [2.5, -0.5], [1.0, 3.0]])
    scale = np.array([1.0, 2.0, 0.5])
    z_sig = rng.uniform(0.1, 1.0, (n, 3))
    z_vel = rng.normal(0, 0.2, (n, 2))
    moved = rng.random(n) < 0.7
    dt, qx, qv, vs, vv, alpha = 0.2, 1e-5, 0.02, 1e-4, 1e-4, 2.0
    m_fast, c_fast = mean.copy(), cov.copy()
    kernels.rssi_ekf_step(m_fast, c_fast, np.ones(n, bool), moved, z_sig, z_vel, tx, scale, alpha, dt, qx, qv, vs, vv)
    A = np.block([[np.eye(2), dt * np.eye(2)], [np.zeros((2, 2)), np.eye(2)]])
    for i in range(n):
        q = qx if moved[i] else 0.0
        Q = np.block([[(q + dt * dt * qv) * np.eye(2), dt * qv * np.eye(2)], [dt * qv * np.eye(2), qv * np.eye(2)]])
        x = A @ mean[i]
        P = A @ cov[i] @ A.T + Q
        d = x[:2] - tx
        r2 = (d ** 2).sum(axis=1)
        h = scale * r2 ** (-alpha / 2)
        H = np.zeros((5, 4))
        H[:3, :2] = (-alpha * h / r2)[:, None] * d
        H[3, 2] = H[4, 3] = 1.0
        R = np.diag([vs] * 3 + [vv] * 2)
        innov = np.concatenate([z_sig[i] - h, z_vel[i] - x[2:]])
        S = H @ P @ H.T + R
        K = P @ H.T @ np.linalg.inv(S)
        np.testing.assert_allclose(m_fast[i], x + K @ innov, rtol=1e-8, atol=1e-12)
        np.testing.assert_allclose(c_fast[i], P - K @ S @ K.T, rtol=1e-7, atol=1e-14)


def _cell_list(pos, x0, y0, csize, ncx, ncy, blocks=2):
    start = np.zeros(ncx * ncy + 1, np.int64)
    order = np.empty(len(pos), np.int64)
    spos = np.empty_like(pos)
    kernels.build_cell_list(pos, x0, y0, csize, ncx, ncy, start, order, spos, np.empty(len(pos), np.int64), blocks)
    return start, order, spos


def test_cell_list_partitions_robots(rng):
    pos = rng.uniform(0, 2, (500, 2))
    start, order, spos = _cell_list(pos, 0.0, 0.0, 0.25, 8, 8)
    assert sorted(order) == list(range(500))
    np.testing.assert_array_equal(spos, pos[order])
    for c in range(64):
        members = order[start[c]:start[c + 1]]
        gx = np.minimum((pos[members, 0] / 0.25).astype(int), 7)
        gy = np.minimum((pos[members, 1] / 0.25).astype(int), 7)
        assert np.all(gy * 8 + gx == c)


@pytest.mark.parametrize("layout", ["uniform", "corner", "one row"])
def test_the_cell_list_is_the_stable_sort_by_cell(rng, layout):
    """For any number of blocks (threads), also where the robots crowd into a few cells, or one
    row (blocks with no robots)."""
    pos = {"uniform": rng.uniform(0, 2, (3000, 2)), "corner": rng.uniform(0, 0.3, (3000, 2)),
           "one row": np.column_stack([rng.uniform(0, 2, 3000), np.full(3000, 1.1)])}[layout]
    cell = np.minimum((pos[:, 1] / 0.1).astype(int), 19) * 20 + np.minimum((pos[:, 0] / 0.1).astype(int), 19)
    expect = np.argsort(cell, kind="stable")
    for blocks in (1, 2, 3, 7, 400, 401):
        start, order, spos = _cell_list(pos, 0.0, 0.0, 0.1, 20, 20, blocks)
        np.testing.assert_array_equal(order, expect)
        np.testing.assert_array_equal(spos, pos[expect])
        np.testing.assert_array_equal(start, np.searchsorted(cell[expect], np.arange(401)))


def test_motion_without_retries_matches_brute_force(rng):
    d = dm.builtin("two-obstacles")
    cmap = CollisionMap.from_domain(d, resolution_m=0.015)
    n = 400
    pos = rng.uniform(0, 2, (n, 2))
    pos = pos[cmap.is_free(pos)][:300]
    n = len(pos)
    heading = rng.uniform(-np.pi, np.pi, n)
    u_turn, u_heading = rng.random(n), rng.random(n)
    turn = np.where(u_turn < 0.3, (2 * u_heading - 1) * np.pi, np.nan)
    normals = rng.standard_normal((n, 2))
    noise = 0.003 * normals
    r, step_m = 0.06, 0.04
    csize = 0.125
    start, order, spos = _cell_list(pos, 0.0, 0.0, csize, 16, 16)
    out = [np.empty((n, 2)), np.empty(n), np.empty(n), np.empty(n)]
    g = cmap.grid
    kernels.motion_step(pos, heading, np.ones(n, bool),
                        (cmap.clearance, cmap.coarse_clearance, 0.0, 0.0, g.cell_m[0], g.cell_m[1]),
                        (step_m, r, False, 0, 0.3),
                        (u_turn, u_heading, normals, 0.003, np.zeros(0),
                         (False, np.uint64(0), np.uint64(0), 0, np.arange(n))),
                        (start, order, spos, 0.0, 0.0, csize, 16, 16), tuple(out), kernels.NO_ESTIMATOR)
    new_pos, new_heading, dist, dphi = out
    for i in range(n):
        th = heading[i] if np.isnan(turn[i]) else turn[i]
        prop = pos[i] + step_m * np.array([np.cos(th), np.sin(th)]) + noise[i]
        samples = pos[i] + np.linspace(0, 1, 200)[:, None] * (prop - pos[i])
        hits_wall = not cmap.is_free(samples).all()
        others = np.delete(pos, i, axis=0)
        d1 = np.linalg.norm(others - prop, axis=1)
        d0 = np.linalg.norm(others - pos[i], axis=1)
        approaches = np.any((d1 < r) & (d1 < d0))
        ok = not hits_wall and not approaches
        assert new_heading[i] == pytest.approx(th)
        assert dphi[i] == pytest.approx(_wrap(th - heading[i]))
        np.testing.assert_allclose(new_pos[i], prop if ok else pos[i])
        assert dist[i] == (step_m if ok else 0.0)


def test_collision_map_is_conservative(rng):
    d = dm.builtin("four-obstacles")
    cmap = CollisionMap.from_domain(d, resolution_m=0.02)
    g = cmap.grid
    free_cells = np.argwhere(cmap.blocked == 0)
    pick = free_cells[rng.choice(len(free_cells), 5000)]
    pts = np.column_stack([g.origin_m[0] + (pick[:, 1] + rng.random(5000)) * g.cell_m[0],
                           g.origin_m[1] + (pick[:, 0] + rng.random(5000)) * g.cell_m[1]])
    assert d.is_free(pts).all()
    # clearance (cells) is a lower bound of the distance from a cell centre to any blocked cell
    iy, ix = np.nonzero(cmap.blocked)
    centres = g.centres()
    for cy, cx in pick[:200]:
        dist = np.min(np.hypot(centres[iy, ix, 0] - centres[cy, cx, 0], centres[iy, ix, 1] - centres[cy, cx, 1]))
        assert cmap.clearance[cy, cx] * g.cell_m[0] <= dist + 1e-12
        assert cmap.coarse_clearance[cy >> 3, cx >> 3] <= cmap.clearance[cy, cx]


def test_path_blocked_matches_dense_sampling(rng):
    d = dm.builtin("five-small-squares")
    cmap = CollisionMap.from_domain(d, resolution_m=0.01)
    g = cmap.grid
    for _ in range(300):
        a = rng.uniform(0.3, 1.7, 2)
        b = a + rng.normal(0, 0.05, 2)
        dense = not cmap.is_free(a + np.linspace(0, 1, 400)[:, None] * (b - a)).all()
        fast = kernels.path_blocked(cmap.clearance, g.origin_m[0], g.origin_m[1], g.cell_m[0], g.cell_m[1], *a, *b)
        # sampling every half cell may only miss corner clips that dense sampling catches
        assert fast <= dense
        if not cmap.is_free(b):
            assert fast


def _one_step(pos, heading, *, reflect, retries, pool=(), radius=0.0, step_m=0.04):
    """One motion step in the empty 2 m square without turns or noise."""
    cmap = CollisionMap.from_domain(dm.builtin("empty"), resolution_m=0.01)
    g = cmap.grid
    pos, heading = np.asarray(pos, float), np.asarray(heading, float)
    n = len(pos)
    start, order, spos = _cell_list(pos, 0.0, 0.0, 0.25, 8, 8)
    out = (np.empty((n, 2)), np.empty(n), np.empty(n), np.empty(n))
    waited = kernels.motion_step(pos, heading, np.ones(n, bool),
                                 (cmap.clearance, cmap.coarse_clearance, 0.0, 0.0, g.cell_m[0], g.cell_m[1]),
                                 (step_m, radius, reflect, retries, 0.0),
                                 (np.ones(n), np.zeros(n), np.zeros((n, 2)), 0.0, np.asarray(pool, float),
                                  (False, np.uint64(0), np.uint64(0), 0, np.arange(n))),
                                 (start, order, spos, 0.0, 0.0, 0.25, 8, 8), out, kernels.NO_ESTIMATOR)
    return (*out, waited)


def test_reflect_off_a_wall_mirrors_the_blocked_component():
    a = np.deg2rad(150.0)  # towards the left wall, 3 cm away: the x component flips, the y component stays
    new_pos, new_heading, dist, _, waited = _one_step([[0.03, 1.0]], [a], reflect=True, retries=1)
    np.testing.assert_allclose(new_heading, [np.deg2rad(30.0)])
    np.testing.assert_allclose(new_pos[0], [0.03 + 0.04 * np.cos(np.deg2rad(30)), 1.0 + 0.04 * np.sin(np.deg2rad(30))])
    assert dist[0] == 0.04 and waited == 0
    # into a corner both components flip
    new_pos, new_heading, _, _, _ = _one_step([[0.02, 0.02]], [np.deg2rad(-135.0)], reflect=True, retries=1)
    np.testing.assert_allclose(new_heading, [np.deg2rad(45.0)])


def test_reflect_off_a_robot_mirrors_about_the_line_between_them():
    # robot 0 heads at robot 1, 5 cm ahead (radius 6 cm): its heading is mirrored about the line joining them
    pos = [[1.0, 1.0], [1.05, 1.0]]
    new_pos, new_heading, _, _, _ = _one_step(pos, [0.0, np.pi / 2], reflect=True, retries=1, radius=0.06)
    assert new_heading[0] == pytest.approx(np.pi) or new_heading[0] == pytest.approx(-np.pi)
    np.testing.assert_allclose(new_pos[0], [0.96, 1.0], atol=1e-12)
    np.testing.assert_allclose(new_pos[1], [1.05, 1.04], atol=1e-12)  # robot 1 moves away: not blocked


def test_retries_draw_headings_from_the_pool_then_wait():
    # a blocked move takes the next pool entry as heading (2 u - 1) pi: u = 0.5 is heading 0, away from the wall
    new_pos, new_heading, dist, _, waited = _one_step([[0.03, 1.0]], [np.pi], reflect=False, retries=3,
                                                      pool=[0.5, 0.9, 0.9])
    assert new_heading[0] == 0.0 and dist[0] == 0.04 and waited == 0
    np.testing.assert_allclose(new_pos[0], [0.07, 1.0])
    # pool entries that stay blocked are used up in order; when the retries run out the robot waits
    new_pos, new_heading, dist, _, waited = _one_step([[0.03, 1.0]], [np.pi], reflect=False, retries=2,
                                                      pool=[1.0, 0.98, 0.5])
    assert waited == 1 and dist[0] == 0.0 and new_heading[0] == pytest.approx((2 * 0.98 - 1) * np.pi)
    np.testing.assert_allclose(new_pos[0], [0.03, 1.0])
    # an empty pool: the robot waits at once
    *_, waited = _one_step([[0.03, 1.0]], [np.pi], reflect=False, retries=5, pool=[])
    assert waited == 1


@pytest.mark.parametrize("fix_distance", [-1.0, 0.3])
def test_the_fused_counter_step_is_the_kernels_one_after_another(rng, fix_distance):
    """With a counter-based stream motion_step runs each robot's EKF in its own loop, its normals
    drawn there: the same bits as the motion kernel, fill_normals and odometry_ekf_step in turn
    (some robots inactive, a crowd that retries, and Type I fixes near the walls)."""
    from swarmmap.sim import streams

    cmap = CollisionMap.from_domain(dm.builtin("four-obstacles"), resolution_m=0.015)
    g = cmap.grid
    pos = rng.uniform(0.05, 1.95, (900, 2))
    pos = pos[cmap.is_free(pos)][:600]
    n = len(pos)
    heading = rng.uniform(-np.pi, np.pi, n)
    active = rng.random(n) > 0.1
    mean = np.column_stack([pos + 0.01 * rng.standard_normal((n, 2)), heading])
    cov = _random_spd(rng, n, 3, 0.01)
    keys, robot = np.array([11, 12], np.uint64), rng.permutation(n) + 5
    start, order, spos = _cell_list(pos, 0.0, 0.0, 0.25, 8, 8)
    ekf = (1e-5, 1e-6, 1e-3, 1e-2, 5e-2, 1e-2, fix_distance, 0.0, 2.0, 0.0, 2.0)
    args = (pos, heading, active, (cmap.clearance, cmap.coarse_clearance, 0.0, 0.0, g.cell_m[0], g.cell_m[1]),
            (0.04, 0.06, True, 5, 0.2),
            (np.empty(0), np.empty(0), np.empty((0, 2)), 0.002, np.empty(0), (True, keys[0], keys[1], 9, robot)),
            (start, order, spos, 0.0, 0.0, 0.25, 8, 8))
    fused = (np.empty((n, 2)), np.empty(n), np.empty(n), np.empty(n)), np.empty((n, 3)), np.empty((n, 3, 3))
    waited = kernels.motion_step(*args, fused[0], (True, ekf, mean, cov, fused[1], fused[2]))
    apart = (np.empty((n, 2)), np.empty(n), np.empty(n), np.empty(n)), np.empty((n, 3)), np.empty((n, 3, 3))
    assert kernels.motion_step(*args, apart[0], kernels.NO_ESTIMATOR) == waited > 0
    normals = np.empty((n, 7 if fix_distance >= 0 else 5))
    streams.fill_normals(keys[1], 9, robot, normals)
    out_pos, out_heading, dist, dphi = apart[0]
    kernels.odometry_ekf_step(mean, cov, active, dist, dphi, out_heading, out_pos, normals, ekf, apart[1], apart[2])
    for a, b in zip((*fused[0], *fused[1:]), (*apart[0], *apart[1:])):
        np.testing.assert_array_equal(a, b)
    assert np.all(fused[0][0][~active] == pos[~active]) and not np.array_equal(fused[1], mean)
