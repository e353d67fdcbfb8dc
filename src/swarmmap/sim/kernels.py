"""Numba kernels of the swarm simulator: one fused loop per step over robots.

These loops are unavoidable (bounded per-robot retries, a cell-list neighbour search, small
per-robot matrix updates), so they are compiled with numba; each has a slow, obviously-correct
NumPy/Python reference in ``tests/test_sim_kernels.py``. The kernels are deterministic: every
random number is drawn beforehand from the run's ``numpy.random.Generator`` and passed in, or
computed from a counter-based stream (:mod:`swarmmap.sim.streams`) keyed by that generator.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from . import streams

FREE = -2
OBSTACLE = -1
COARSE_SHIFT = 3  # coarse clearance blocks are 2**3 = 8 cells per side (CollisionMap.coarse_clearance)


@njit(cache=True, inline="always")
def _blocked_at(clearance, gx0, gy0, gdx, gdy, x, y):
    ny, nx = clearance.shape
    fx = (x - gx0) / gdx
    fy = (y - gy0) / gdy
    if not (fx >= 0.0 and fy >= 0.0 and fx <= nx and fy <= ny):  # also catches NaN
        return True
    ix = min(int(fx), nx - 1)
    iy = min(int(fy), ny - 1)
    return clearance[iy, ix] == 0


@njit(cache=True)
def path_blocked(clearance, gx0, gy0, gdx, gdy, x0, y0, x1, y1):
    """Whether the segment (x0, y0)-(x1, y1) meets a blocked cell (clearance 0), sampled every half cell."""
    step = 0.5 * min(gdx, gdy)
    length = math.sqrt((x1 - x0) ** 2 + (y1 - y0) ** 2)
    n = int(length / step) + 1
    for k in range(1, n + 1):
        f = k / n
        if _blocked_at(clearance, gx0, gy0, gdx, gdy, x0 + f * (x1 - x0), y0 + f * (y1 - y0)):
            return True
    return False


@njit(cache=True, parallel=True)
def build_cell_list(pos, cx0, cy0, csize, ncx, ncy, start, order, spos, cell, blocks):
    """Counting sort of robots into square cells of side ``csize`` (>= the sensing radius), in
    parallel (numba ``prange``) over ``blocks`` ranges of cells (the thread count).

    Robots of cell ``c`` are ``order[start[c]:start[c + 1]]``, in increasing index (the stable
    sort, so the same for any ``blocks``); ``start`` has ncx*ncy + 1 entries; ``spos[k] =
    pos[order[k]]`` keeps neighbours contiguous in memory; ``cell`` (N,) int64 is a work array.
    All four are the caller's, reused between steps: fresh ones cost their page faults each step.

    Each block reads every robot's cell and counts and places only those in its range of cells:
    ``start[c]`` counts up to the end of cell c, and robots taken last first count it back down
    to the cell's first slot. A block's robots follow the blocks below it, whose counts a serial
    sum of ``blocks`` numbers gives. Splitting the robots instead (strips of rows, each sorted
    over its cells) was slower than the serial sort (docs/notes/simulator-speed.md).
    """
    n = pos.shape[0]
    ncell = ncx * ncy
    for i in prange(n):
        cell[i] = min(max(int((pos[i, 1] - cy0) / csize), 0), ncy - 1) * ncx \
            + min(max(int((pos[i, 0] - cx0) / csize), 0), ncx - 1)
    below = np.zeros(blocks + 1, np.int64)  # below[b]: the robots in the cells of blocks < b
    for b in prange(blocks):
        c0, c1 = b * ncell // blocks, (b + 1) * ncell // blocks
        start[c0:c1] = 0
        m = 0
        for i in range(n):
            c = cell[i]
            if c0 <= c < c1:
                start[c] += 1
                m += 1
        below[b + 1] = m
    for b in range(blocks):
        below[b + 1] += below[b]
    for b in prange(blocks):
        c0, c1 = b * ncell // blocks, (b + 1) * ncell // blocks
        end = below[b]
        for c in range(c0, c1):
            end += start[c]
            start[c] = end
        for i in range(n - 1, -1, -1):
            c = cell[i]
            if c0 <= c < c1:
                start[c] -= 1
                order[start[c]] = i
                spos[start[c], 0] = pos[i, 0]
                spos[start[c], 1] = pos[i, 1]
    start[ncell] = n


@njit(cache=True, parallel=True)
def gather_rows(p, src, out):
    """out[i] = src[p[i]] for (N, k) arrays, in parallel: the storage sort's copy of every state
    array, faster than NumPy's indexing, which is serial (docs/notes/simulator-speed.md)."""
    for i in prange(p.shape[0]):
        for j in range(src.shape[1]):
            out[i, j] = src[p[i], j]


@njit(cache=True)
def _approaching_robot(i, px, py, x, y, spos, r2, start, order, cx0, cy0, csize, ncx, ncy, robot, nearest):
    """Index of a robot within the sensing radius of (px, py) that the move from (x, y) approaches,
    else FREE: the first the cell list gives, or with ``nearest`` the one nearest (px, py), the
    smallest id ``robot[j]`` among equals, which does not depend on the cell list or the storage
    order (a counter-based stream's reflections)."""
    # only the cells the disc of radius r around (px, py) overlaps (at most 2 x 2 when csize >= 2r)
    r = math.sqrt(r2)
    inv = 1.0 / csize
    x_lo = min(max(int((px - r - cx0) * inv), 0), ncx - 1)
    x_hi = min(max(int((px + r - cx0) * inv), 0), ncx - 1)
    y_lo = min(max(int((py - r - cy0) * inv), 0), ncy - 1)
    y_hi = min(max(int((py + r - cy0) * inv), 0), ncy - 1)
    best, best_d = FREE, math.inf
    for yy in range(y_lo, y_hi + 1):
        for xx in range(x_lo, x_hi + 1):
            c = yy * ncx + xx
            for k in range(start[c], start[c + 1]):
                dx1 = px - spos[k, 0]
                dy1 = py - spos[k, 1]
                d1 = dx1 * dx1 + dy1 * dy1
                if d1 < r2 and order[k] != i:
                    dx0 = x - spos[k, 0]
                    dy0 = y - spos[k, 1]
                    if d1 < dx0 * dx0 + dy0 * dy0:
                        j = order[k]
                        if not nearest:
                            return j
                        if d1 < best_d or (d1 == best_d and robot[j] < robot[best]):
                            best, best_d = j, d1
    return best


@njit(cache=True)
def _check_move(i, x, y, px, py, spos, clearance, coarse, gx0, gy0, gdx, gdy, r2, start, order,
                cx0, cy0, csize, ncx, ncy, robot, nearest):
    # Fast path: the whole move lies within the clearance disc around the current cell centre.
    ny, nx = clearance.shape
    ix = min(max(int((x - gx0) / gdx), 0), nx - 1)
    iy = min(max(int((y - gy0) / gdy), 0), ny - 1)
    reach = math.sqrt((px - x) ** 2 + (py - y) ** 2) + math.sqrt(gdx * gdx + gdy * gdy)
    if coarse[iy >> COARSE_SHIFT, ix >> COARSE_SHIFT] * min(gdx, gdy) <= reach and path_blocked(clearance, gx0, gy0, gdx, gdy, x, y, px, py):
        return OBSTACLE
    if r2 > 0.0:
        return _approaching_robot(i, px, py, x, y, spos, r2, start, order, cx0, cy0, csize, ncx, ncy, robot, nearest)
    return FREE


@njit(cache=True)
def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


NO_ESTIMATOR = (False, (0.0,) * 11, np.empty((0, 3)), np.empty((0, 3, 3)), np.empty((0, 3)), np.empty((0, 3, 3)))
"""The estimator argument of :func:`motion_step` where it runs none."""


@njit(cache=True, parallel=True)
def motion_step(pos, heading, active, collision, motion, draws, cells, out, estimator):
    """Advance every robot one step of the correlated random walk with avoidance (eq. 4.1 / 5.1).

    Parameters
    ----------
    pos : (N, 2) true positions, m. heading : (N,) rad. active : (N,) bool; inactive robots stay put.
    collision : (clearance, coarse, gx0, gy0, gdx, gdy), the collision map as clearance in cells
        (uint8 (ny, nx), 0 = blocked; :attr:`CollisionMap.clearance`), its 8 x 8 block minimum
        (:attr:`CollisionMap.coarse_clearance`) and its grid's origin and cell size, m.
    motion : (step_m, radius_m, reflect, max_retries, p_turn): v * dt, m; the sensing radius for
        robot-robot avoidance, m (0 disables it); specular reflection first (section 4.7), then
        random headings; new headings tried after a rejected move before the robot waits in place;
        p_th.
    draws : (u_turn, u_heading, normals, noise_std, pool, stream). NumPy's stream (``stream[0]``
        False): a robot whose uniform ``u_turn[i] < p_turn`` takes the new heading
        (2 u_heading[i] - 1) pi; the actuation noise W = noise_std * normals[i, :2], m; ``pool``,
        uniforms in [0, 1) consumed in order for avoidance headings (when exhausted, robots that
        still need a heading wait this step). A counter-based stream, ``stream`` = (True, key,
        normal_key, step, robot): the same with robot ``robot[i]``'s uniforms of ``step`` under ``key``
        (:func:`~swarmmap.sim.streams.uniform`): slot 0 for the turn test, 1 for its heading and
        2 + a for the heading after attempt a, and W its normal pair 0 under ``normal_key``
        (:func:`~swarmmap.sim.streams.normal_pair`); ``u_turn``, ``u_heading``,
        ``normals`` and ``pool`` unused.
    cells : (start, order, spos, cx0, cy0, csize, ncx, ncy), the cell list of ``pos``
        (:func:`build_cell_list`).
    out : (out_pos, out_heading, out_dist, out_dphi), written: new positions and headings, the
        commanded distance travelled (0 when waiting) and the heading change (wrapped to [-pi, pi)).
    estimator : (fused, ekf, mean, cov, mean_out, cov_out), or :data:`NO_ESTIMATOR`. With ``fused`` (a
        counter-based stream and the odometry models), each robot's :func:`odometry_ekf_step`
        follows its move in the same loop, its sensors' normals pairs 1-3 under ``normal_key``:
        one parallel region a step in place of three, as a short region loses more of its time
        to waking and waiting for the threads (docs/notes/simulator-speed.md). ``ekf`` as there.

    Every robot's moves read only the step's start positions, so they run in parallel (numba
    ``prange``) with the result of the serial loop at any thread count. With NumPy's stream the
    moves after a robot's first pool draw run in a second, serial phase in cell-list order, which
    decides which robot takes which pool entry; a counter-based stream needs no second phase.
    Returns the number of robots that waited.
    """
    clearance, coarse, gx0, gy0, gdx, gdy = collision
    step_m, radius_m, reflect, max_retries, p_turn = motion
    u_turn, u_heading, normals, noise_std, pool, stream = draws
    counter, key, normal_key, t_step, robot = stream
    start, order, spos, cx0, cy0, csize, ncx, ncy = cells
    out_pos, out_heading, out_dist, out_dphi = out
    fused, ekf, mean, cov, mean_out, cov_out = estimator
    fix_distance = ekf[6]
    n = pos.shape[0]
    r2 = radius_m * radius_m
    nearest = counter and reflect  # the robot to mirror about must not depend on the cell list
    state = np.empty(n, np.int64)  # 0 moved, 1 gave up (waits), 2 needs a pool heading after attempt[i]
    attempt_at = np.empty(n, np.int64)
    waited = 0
    for ii in prange(n):  # waited is an integer sum: the same at any thread count
        i = order[ii]
        if counter:
            w0, w1 = streams.normal_pair(normal_key, t_step, robot[i], 0)
            wx, wy = noise_std * w0, noise_std * w1
        else:
            wx, wy = noise_std * normals[i, 0], noise_std * normals[i, 1]
        x = pos[i, 0]
        y = pos[i, 1]
        th0 = heading[i]
        out_pos[i, 0] = x
        out_pos[i, 1] = y
        out_dist[i] = 0.0
        if not active[i]:
            out_heading[i] = th0
            out_dphi[i] = 0.0
            state[i] = 0
            if fused:
                _odometry_update(i, mean, cov, active, out_dist, out_dphi, out_heading, out_pos, (0.0,) * 5, ekf,
                                 mean_out, cov_out)  # copies the estimate of an inactive robot
            continue
        th = th0
        if counter:
            if streams.uniform(key, t_step, robot[i], 0) < p_turn:
                th = (2.0 * streams.uniform(key, t_step, robot[i], 1) - 1.0) * math.pi
        elif u_turn[i] < p_turn:
            th = (2.0 * u_heading[i] - 1.0) * math.pi
        state[i] = 1
        for attempt in range(max_retries + 1):
            ux = math.cos(th)
            uy = math.sin(th)
            px = x + step_m * ux + wx
            py = y + step_m * uy + wy
            hit = _check_move(i, x, y, px, py, spos, clearance, coarse, gx0, gy0, gdx, gdy, r2, start, order,
                              cx0, cy0, csize, ncx, ncy, robot, nearest)
            if hit == FREE:
                out_pos[i, 0] = px
                out_pos[i, 1] = py
                out_dist[i] = step_m
                state[i] = 0
                break
            if attempt == max_retries:
                break
            if reflect and attempt == 0:
                if hit >= 0:  # mirror the heading about the line between the two robots
                    nx_ = pos[hit, 0] - x
                    ny_ = pos[hit, 1] - y
                    nn = math.sqrt(nx_ * nx_ + ny_ * ny_)
                    if nn > 0.0:
                        nx_ /= nn
                        ny_ /= nn
                        d = ux * nx_ + uy * ny_
                        th = math.atan2(uy - 2.0 * d * ny_, ux - 2.0 * d * nx_)
                        continue
                else:  # an axis-aligned mirror: flip the blocked velocity component
                    bx = path_blocked(clearance, gx0, gy0, gdx, gdy, x, y, x + step_m * ux + wx, y)
                    by = path_blocked(clearance, gx0, gy0, gdx, gdy, x, y, x, y + step_m * uy + wy)
                    fx = -ux if (bx or not by) else ux
                    fy = -uy if (by or not bx) else uy
                    th = math.atan2(fy, fx)
                    continue
            if counter:
                th = (2.0 * streams.uniform(key, t_step, robot[i], 2 + attempt) - 1.0) * math.pi
                continue
            state[i] = 2  # the next heading comes from the shared pool: phase two
            attempt_at[i] = attempt
            break
        out_heading[i] = th
        out_dphi[i] = _wrap(th - th0)
        if state[i] == 1:
            waited += 1
        if fused:  # robot i's estimator step, its sensors' normals pairs 1-3 of the counter stream
            r_id = robot[i]
            n2, n3 = streams.normal_pair(normal_key, t_step, r_id, 1)
            n4, n5 = streams.normal_pair(normal_key, t_step, r_id, 2)
            n6 = streams.normal_pair(normal_key, t_step, r_id, 3)[0] if fix_distance >= 0.0 else 0.0
            _odometry_update(i, mean, cov, active, out_dist, out_dphi, out_heading, out_pos, (n2, n3, n4, n5, n6), ekf,
                             mean_out, cov_out)
    k = 0
    for ii in range(0 if counter else n):  # phase two, serial: the pool's headings in cell-list order
        i = order[ii]
        if state[i] != 2:
            continue
        x = pos[i, 0]
        y = pos[i, 1]
        wx = noise_std * normals[i, 0]
        wy = noise_std * normals[i, 1]
        th = out_heading[i]
        attempt = attempt_at[i]
        state[i] = 1
        while k < pool.shape[0]:
            th = (2.0 * pool[k] - 1.0) * math.pi
            k += 1
            attempt += 1
            px = x + step_m * math.cos(th) + wx
            py = y + step_m * math.sin(th) + wy
            hit = _check_move(i, x, y, px, py, spos, clearance, coarse, gx0, gy0, gdx, gdy, r2, start, order,
                              cx0, cy0, csize, ncx, ncy, robot, nearest)
            if hit == FREE:
                out_pos[i, 0] = px
                out_pos[i, 1] = py
                out_dist[i] = step_m
                state[i] = 0
                break
            if attempt == max_retries:
                break
        waited += state[i]
        out_heading[i] = th
        out_dphi[i] = _wrap(th - heading[i])
    return waited


@njit(cache=True)
def _odometry_update(i, mean, cov, active, dist, dphi, heading, true_xy, nz, ekf, mean_out, cov_out):
    """Robot i's step of :func:`odometry_ekf_step` with its sensors' standard normals
    ``nz`` = (n2, n3, n4, n5, n6)."""
    q_xy, q_phi, std_dist, std_dphi, std_compass, std_fix, fix_distance, xmin, xmax, ymin, ymax = ekf
    n2, n3, n4, n5, n6 = nz
    if not active[i]:
        for a in range(3):
            mean_out[i, a] = mean[i, a]
            for b in range(3):
                cov_out[i, a, b] = cov[i, a, b]
        return
    vd = std_dist * std_dist
    vp = std_dphi * std_dphi
    vc = std_compass * std_compass
    vf = std_fix * std_fix
    d = dist[i] + std_dist * n2
    phi = mean[i, 2] + dphi[i] + std_dphi * n3
    c = math.cos(phi)
    s = math.sin(phi)
    a = -d * s
    b = d * c
    x = mean[i, 0] + b
    y = mean[i, 1] - a
    p00 = cov[i, 0, 0]; p01 = cov[i, 0, 1]; p02 = cov[i, 0, 2]
    p11 = cov[i, 1, 1]; p12 = cov[i, 1, 2]; p22 = cov[i, 2, 2]
    # F P F^T with F = [[1, 0, a], [0, 1, b], [0, 0, 1]], plus G M G^T, G = [[c, a], [s, b], [0, 1]]
    q00 = p00 + 2.0 * a * p02 + a * a * p22 + vd * c * c + vp * a * a
    q01 = p01 + a * p12 + b * p02 + a * b * p22 + vd * c * s + vp * a * b
    q11 = p11 + 2.0 * b * p12 + b * b * p22 + vd * s * s + vp * b * b
    q02 = p02 + a * p22 + vp * a
    q12 = p12 + b * p22 + vp * b
    q22 = p22 + vp + q_phi
    if dist[i] > 0.0:
        q00 += q_xy
        q11 += q_xy
    # compass: z = phi + n
    innov = _wrap(heading[i] + std_compass * n4 - phi)
    S = q22 + vc
    k0 = q02 / S; k1 = q12 / S; k2 = q22 / S
    x += k0 * innov; y += k1 * innov; phi += k2 * innov
    q00 -= k0 * q02; q01 -= k0 * q12; q02 -= k0 * q22
    q11 -= k1 * q12; q12 -= k1 * q22; q22 -= k2 * q22
    if fix_distance >= 0.0:
        tx = true_xy[i, 0]
        ty = true_xy[i, 1]
        if min(tx - xmin, xmax - tx, ty - ymin, ymax - ty) <= fix_distance:
            innov = tx + std_fix * n5 - x  # fix on x
            S = q00 + vf
            k0 = q00 / S; k1 = q01 / S; k2 = q02 / S
            x += k0 * innov; y += k1 * innov; phi += k2 * innov
            q11 -= k1 * q01; q12 -= k1 * q02; q22 -= k2 * q02
            q00, q01, q02 = q00 - k0 * q00, q01 - k0 * q01, q02 - k0 * q02
            innov = ty + std_fix * n6 - y  # fix on y
            S = q11 + vf
            k0 = q01 / S; k1 = q11 / S; k2 = q12 / S
            x += k0 * innov; y += k1 * innov; phi += k2 * innov
            q00 -= k0 * q01; q02 -= k0 * q12; q22 -= k2 * q12
            q01, q11, q12 = q01 - k1 * q01, q11 - k1 * q11, q12 - k1 * q12
    mean_out[i, 0] = x; mean_out[i, 1] = y; mean_out[i, 2] = phi
    cov_out[i, 0, 0] = q00; cov_out[i, 0, 1] = q01; cov_out[i, 0, 2] = q02
    cov_out[i, 1, 0] = q01; cov_out[i, 1, 1] = q11; cov_out[i, 1, 2] = q12
    cov_out[i, 2, 0] = q02; cov_out[i, 2, 1] = q12; cov_out[i, 2, 2] = q22


@njit(cache=True, parallel=True)
def odometry_ekf_step(mean, cov, active, dist, dphi, heading, true_xy, normals, ekf, mean_out, cov_out):
    """Unicycle EKF of the Pheeno robots (thesis section 4.7), one step per robot, into
    ``mean_out``/``cov_out`` (which may be ``mean``/``cov`` themselves).

    ``ekf`` = (q_xy, q_phi, std_dist, std_dphi, std_compass, std_fix, fix_distance, xmin, xmax,
    ymin, ymax). Sensors (simulated here from the truth and the standard normals ``normals[:, 2:]``): encoder
    increments z_d = dist + std_dist n2, z_phi = dphi + std_dphi n3, compass z_c = heading +
    std_compass n4 and, for robots within ``fix_distance`` of the boundary (Type I; pass a
    negative distance to disable), an absolute fix z = true_xy + std_fix (n5, n6).

    State s = [x, y, phi]. Prediction with the encoder increments u = (z_d, z_phi) as the input
    of the odometry model: phi' = phi + z_phi, x' = x + z_d cos phi', y' = y + z_d sin phi';
    P' = F P F^T + G M G^T + Q with M = diag(std_dist^2, std_dphi^2) and Q = diag(q_xy, q_xy, q_phi),
    the slip noise q_xy only for robots that moved (``dist > 0``: a robot knows when it waited).
    Scalar sequential updates are exact since the compass and the fix are linear in the state.
    Written out with scalars (3 x 3 symmetric P): no allocation in the loop.
    """
    fix = ekf[6] >= 0.0  # normals has columns 5 and 6 only then
    for i in prange(mean.shape[0]):  # robots are independent: the same result at any thread count
        nz = (normals[i, 2], normals[i, 3], normals[i, 4], normals[i, 5] if fix else 0.0, normals[i, 6] if fix else 0.0)
        _odometry_update(i, mean, cov, active, dist, dphi, heading, true_xy, nz, ekf, mean_out, cov_out)


@njit(cache=True)
def record_frame(robot, active, lost_at_s, t_s, mean, cov, true_xy, where, ids, cols):
    """The PoseLog rows of the robots live at ``t_s`` (active and not yet lost), in increasing
    robot id: ids[k] and cols[:, k] = (x, y, cxx, cxy, cyy, true_x, true_y) for k < the returned
    count. ``robot`` is a permutation of 0..N-1 (the state's storage order); ``where`` (N,) is a
    work array that inverts it, which takes O(N) where sorting the ids took O(N log N): at
    100,000 robots the sort took as long as a step on two threads (docs/notes/simulator-speed.md)."""
    n = robot.shape[0]
    for i in range(n):
        where[robot[i]] = i
    k = 0
    for r in range(n):
        i = where[r]
        if active[i] and lost_at_s[i] > t_s:
            ids[k] = r
            cols[0, k] = mean[i, 0]
            cols[1, k] = mean[i, 1]
            cols[2, k] = cov[i, 0, 0]
            cols[3, k] = cov[i, 0, 1]
            cols[4, k] = cov[i, 1, 1]
            cols[5, k] = true_xy[i, 0]
            cols[6, k] = true_xy[i, 1]
            k += 1
    return k


@njit(cache=True, inline="always")
def _scalar_update(m, P, K, axis, innov, var, dim):
    """Kalman update of state ``m`` / covariance ``P`` with z = m[axis] + n, n ~ N(0, var); K is scratch."""
    S = P[axis, axis] + var
    for a in range(dim):
        K[a] = P[a, axis] / S
    for a in range(dim):
        m[a] += K[a] * innov
    for a in range(dim):
        for b in range(dim):
            P[a, b] -= K[a] * K[b] * S


@njit(cache=True, parallel=True)
def rssi_ekf_step(mean, cov, active, moved, z_signal, z_vel, tx_pos, tx_scale, alpha, dt, q_x, q_v, var_signal, var_vel):
    """EKF on the linear [X, V] model (eq. 6.1) with RSSI and velocity outputs (eq. 6.2), in place.

    Prediction X' = X + dt V, V' = V with the exact discretisation of the noise when the velocity
    jump W_v happens before the move: Q = [[q_x + dt^2 q_v, dt q_v], [dt q_v, q_v]] per axis
    (q_x only where the robot ``moved``).
    Outputs S_m = tx_scale[m] * ||X - X_m||^-alpha (tx_scale = K_m * Pow_m) and V; the batch EKF
    update is done as sequential scalar updates with every Jacobian taken at the predicted state.
    """
    n = mean.shape[0]
    nt = tx_pos.shape[0]
    for i in prange(n):  # robots are independent: the same result at any thread count
        if not active[i]:
            continue
        P = np.empty((4, 4))  # per robot: scratch of its own thread
        prior = np.empty(4)
        H = np.empty(4)
        PH = np.empty(4)
        K = np.empty(4)
        m = mean[i]
        m[0] += dt * m[2]
        m[1] += dt * m[3]
        C = cov[i]
        for a in range(2):
            for b in range(2):
                # blocks of A C A^T with A = [[I, dt I], [0, I]]
                xx = C[a, b] + dt * (C[a + 2, b] + C[a, b + 2]) + dt * dt * C[a + 2, b + 2]
                xv = C[a, b + 2] + dt * C[a + 2, b + 2]
                vx = C[a + 2, b] + dt * C[a + 2, b + 2]
                P[a, b] = xx
                P[a, b + 2] = xv
                P[a + 2, b] = vx
                P[a + 2, b + 2] = C[a + 2, b + 2]
        qx = q_x if moved[i] else 0.0
        for a in range(2):
            P[a, a] += qx + dt * dt * q_v
            P[a, a + 2] += dt * q_v
            P[a + 2, a] += dt * q_v
            P[a + 2, a + 2] += q_v
        for a in range(4):
            prior[a] = m[a]
        for t in range(nt):
            dx = prior[0] - tx_pos[t, 0]
            dy = prior[1] - tx_pos[t, 1]
            r2 = dx * dx + dy * dy
            h = tx_scale[t] * r2 ** (-0.5 * alpha)
            g = -alpha * h / r2
            H[0] = g * dx
            H[1] = g * dy
            H[2] = 0.0
            H[3] = 0.0
            innov = z_signal[i, t] - h - (H[0] * (m[0] - prior[0]) + H[1] * (m[1] - prior[1]))
            S = var_signal
            for a in range(4):
                PH[a] = P[a, 0] * H[0] + P[a, 1] * H[1]
            S += H[0] * PH[0] + H[1] * PH[1]
            for a in range(4):
                m[a] += PH[a] / S * innov
            for a in range(4):
                for b in range(4):
                    P[a, b] -= PH[a] * PH[b] / S
        for axis in range(2):
            _scalar_update(m, P, K, 2 + axis, z_vel[i, axis] - m[2 + axis], var_vel, 4)
        for a in range(4):
            for b in range(4):
                C[a, b] = 0.5 * (P[a, b] + P[b, a])
