"""The swarm simulator: N point robots on a correlated random walk, each running its estimator.

One batch-first :class:`SwarmState` is advanced by :func:`step`; :func:`simulate` loops it and
records a :class:`~swarmmap.poselog.PoseLog`. Every step (duration dt):

1. motion (eq. 4.1 / 5.1): with probability p_th a new uniform heading; the move v dt u(theta) + W
   is taken if its path stays in free space and does not approach a robot within the sensing
   radius; otherwise new headings are tried (or a specular reflection first), at most
   ``max_retries`` times, and then the robot waits this step (so crowding never stalls a step);
2. sensing: encoder increments, compass and (Type I) boundary fixes, or RSSI and velocity;
3. the estimator update (:mod:`swarmmap.sim.kernels`).

The neighbour search is a cell list (cells of side >= r), O(N) per step. Robot-robot checks use
the positions at the start of the step for every robot (order-independent).
"""
from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass, replace

import numba
import numpy as np

from ..domains.domain import Domain
from ..errors import ParameterError
from ..poselog import PoseLog, PoseLogFile, PoseLogWriter
from . import kernels, streams
from .config import LocalizationConfig, SwarmConfig
from .world import World


@dataclass(eq=False)
class SwarmState:
    """The whole swarm at time ``t_s`` (arrays are batch-first, robots along axis 0).

    robot (N,) robot ids (the state is kept sorted by space for memory locality, see
    :func:`sort_by_cell`); true_xy (N, 2) m; heading (N,) rad; mean (N, k) estimator state ([x, y, phi] for odometry,
    [x, y, vx, vy] for RSSI, [x, y] for exact); cov (N, k, k); active (N,) bool (False once a
    robot is lost); lost_at_s (N,) s (inf = never); waited (int) robots that waited last step;
    keys (2,) uint64, the counter-based streams' keys of the uniforms and the normals
    (:mod:`swarmmap.sim.streams`), or None with ``swarm.random_stream = "numpy"``.
    """

    t_s: float
    step: int
    robot: np.ndarray
    true_xy: np.ndarray
    heading: np.ndarray
    mean: np.ndarray
    cov: np.ndarray
    active: np.ndarray
    lost_at_s: np.ndarray
    waited: int = 0
    keys: np.ndarray | None = None

    @property
    def position_mean(self) -> np.ndarray:
        """Estimated positions (N, 2), m."""
        return self.mean[:, :2]

    @property
    def position_cov(self) -> np.ndarray:
        """Position covariances (N, 2, 2), m^2."""
        return self.cov[:, :2, :2]


def _start_positions(world: World, swarm: SwarmConfig, rng: np.random.Generator) -> np.ndarray:
    n = swarm.robots
    xmin, xmax, ymin, ymax = world.domain.bounds_m
    if swarm.start == "given":
        p = np.asarray(swarm.start_positions_m, dtype=float).reshape(-1, 2)
        ok = world.collision.is_free(p)
        if not ok.all():
            k = int(np.flatnonzero(~ok)[0])
            raise ParameterError(f"swarm.start_positions_m[{k}]", p[k].tolist(), "a free point in the domain")
        return p
    band = swarm.start_band_m
    walls = world.outer_wall_distance() if swarm.start == "boundary" else None
    out = np.empty((0, 2))
    for _ in range(200):
        m = 4 * n + 64
        pts = np.column_stack([rng.uniform(xmin, xmax, m), rng.uniform(ymin, ymax, m)])
        if swarm.start == "boundary":
            d = np.minimum.reduce([pts[:, 0] - xmin, xmax - pts[:, 0], pts[:, 1] - ymin, ymax - pts[:, 1]])
            if walls is not None:
                iy, ix, _ = world.collision.grid.to_index(pts, outside="mask")
                d = np.minimum(d, walls[iy, ix])
            pts = pts[d <= band]
        elif swarm.start == "wall":
            axis, lo = {"left": (0, True), "right": (0, False), "bottom": (1, True), "top": (1, False)}[swarm.start_wall]
            edge = (xmin, xmax, ymin, ymax)[2 * axis + (0 if lo else 1)]
            pts = pts[np.abs(pts[:, axis] - edge) <= band]
        pts = pts[world.collision.is_free(pts) & world.domain.is_free(pts)]
        out = np.vstack([out, pts])
        if len(out) >= n:
            return out[:n]
    raise ParameterError("swarm.start", swarm.start, f"a placement with room for {n} robots: found only {len(out)} "
                         f"free start points (widen swarm.start_band_m = {band})")


def init_state(world: World, swarm: SwarmConfig, loc: LocalizationConfig, rng: np.random.Generator) -> SwarmState:
    """Place the robots and initialise each estimator from an accurate X(0), theta(0) (section 4.3)."""
    n = swarm.robots
    pos = _start_positions(world, swarm, rng)
    heading = rng.uniform(-np.pi, np.pi, n)
    s0, h0 = loc.initial_std_m, loc.initial_heading_std_rad
    if loc.model in ("odometry", "odometry+boundary-fix"):
        mean = np.column_stack([pos + s0 * rng.standard_normal((n, 2)), heading + h0 * rng.standard_normal(n)])
        cov = np.broadcast_to(np.diag([s0 ** 2, s0 ** 2, h0 ** 2]), (n, 3, 3)).copy()
    elif loc.model == "rssi":
        v = swarm.speed_mps * np.column_stack([np.cos(heading), np.sin(heading)])
        sv = loc.velocity_std_mps
        mean = np.column_stack([pos + s0 * rng.standard_normal((n, 2)), v + sv * rng.standard_normal((n, 2))])
        cov = np.broadcast_to(np.diag([s0 ** 2, s0 ** 2, sv ** 2, sv ** 2]), (n, 4, 4)).copy()
    else:  # exact: a known, fixed Gaussian error around the truth
        se = loc.exact_std_m
        mean = pos + se * rng.standard_normal((n, 2))
        cov = np.broadcast_to(np.eye(2) * se ** 2, (n, 2, 2)).copy()
    lost = np.full(n, np.inf)
    n_lost = int(round(swarm.loss_fraction * n))
    if n_lost:
        who = rng.choice(n, size=n_lost, replace=False)
        lost[who] = rng.uniform(0.0, swarm.duration_s, n_lost)
    keys = None
    if swarm.random_stream == "counter":
        streams.check_counter_capacity(swarm, loc, world.domain)
        keys = streams.stream_keys(rng, 2)
    return SwarmState(t_s=0.0, step=0, robot=np.arange(n), true_xy=pos, heading=heading, mean=mean, cov=cov,
                      active=np.ones(n, bool), lost_at_s=lost, keys=keys)


_NO_DRAWS = np.empty(0)  # the counter stream's stand-in for the NumPy stream's uniforms
_NO_NORMALS = np.empty((0, 2))  # and for the normals where the kernel draws them itself

PARALLEL_MIN_ROBOTS = 200
"""Smaller swarms are simulated on one thread. A second thread gains little at this size
(``bench_sim.run`` prints both), and where several runs share the cores the idle OpenMP threads
spin between a step's short parallel regions and slow every run many times over
(docs/simulator.md). The results are the same at any thread count."""

class _Scratch:
    """Work arrays reused between steps: the cell list, per-step motion outputs, the counter
    stream's normals and the arrays of states the loop is done with (:meth:`recycle`). A fresh
    12 MB a step at 100,000 robots costs its page faults again each step, and on two threads
    they take longer than on one (docs/notes/simulator-speed.md)."""

    def __init__(self, world: World, n: int):
        self.start = np.zeros(world.ncx * world.ncy + 1, np.int64)
        self.order = np.empty(n, np.int64)
        self.spos = np.empty((n, 2))
        self.cell = np.empty(n, np.int64)
        self.dist = np.empty(n)
        self.dphi = np.empty(n)
        self.normals = np.empty((0, 0))
        self.spare: list[np.ndarray] = []

    def normals_of(self, n: int, k: int) -> np.ndarray:
        """An (n, k) array for the counter stream's normals, reused while the shape holds."""
        if self.normals.shape != (n, k):
            self.normals = np.empty((n, k))
        return self.normals

    def take(self, shape) -> np.ndarray:
        """An uninitialised float array of ``shape``: a recycled one where there is one."""
        for k, a in enumerate(self.spare):
            if a.shape == shape:
                return self.spare.pop(k)
        return np.empty(shape)

    def recycle(self, old: SwarmState, new: SwarmState) -> None:
        """Keep ``old``'s arrays that ``new`` does not share for the next step to write into: for
        a loop that keeps only the latest state (:func:`simulate`), never for a state still read."""
        shared = {id(a) for a in (new.true_xy, new.heading, new.mean, new.cov)}
        self.spare = [a for a in (old.true_xy, old.heading, old.mean, old.cov)
                      if id(a) not in shared and a.dtype == float and a.flags.c_contiguous and a.flags.writeable]


def step(state: SwarmState, world: World, swarm: SwarmConfig, loc: LocalizationConfig,
         rng: np.random.Generator, *, scratch: _Scratch | None = None) -> SwarmState:
    """Advance the swarm one time step ``swarm.dt_s``; returns the new state (inputs are not modified)."""
    n = state.true_xy.shape[0]
    sc = scratch or _Scratch(world, n)
    dt = swarm.dt_s
    true_xy, heading = sc.take((n, 2)), sc.take((n,))  # the new state's arrays, written by the kernels
    active = state.active & (state.lost_at_s > state.t_s)
    counter = state.keys is not None
    model = loc.model
    odometry = model in ("odometry", "odometry+boundary-fix")
    fused = counter and odometry  # motion and EKF in one parallel loop, every draw made in it
    if counter:  # each robot's draws hashed from (step, robot, draw), in the kernels and in parallel
        u = _NO_DRAWS
        normals = _NO_NORMALS if fused else sc.normals_of(n, streams.normals_per_robot(loc, world.domain))
        if not fused:
            streams.fill_normals(state.keys[1], state.step, state.robot, normals)
        stream = (True, state.keys[0], state.keys[1], state.step, state.robot)
    else:
        u = rng.random(2 * n + n // 4 + 64)  # turn tests, new headings, then the avoidance pool
        normals = rng.standard_normal((n, 2 + streams.SENSOR_NORMALS[model]))  # W (2), then the sensors' noise
        stream = (False, np.uint64(0), np.uint64(0), state.step, state.robot)
    g = world.collision.grid
    xmin, xmax, ymin, ymax = world.domain.bounds_m
    _cell_list(state, world, sc)
    cmap = world.collision
    motion = (state.true_xy, state.heading, active,
              (cmap.clearance, cmap.coarse_clearance, g.origin_m[0], g.origin_m[1], g.cell_m[0], g.cell_m[1]),
              (swarm.speed_mps * dt, swarm.sensing_radius_m, swarm.avoidance == "reflect", swarm.max_retries,
               swarm.turn_probability),
              (u[:n], u[n:2 * n], normals, swarm.motion_noise_std_m, u[2 * n:], stream),
              (sc.start, sc.order, sc.spos, xmin, ymin, world.cell_m, world.ncx, world.ncy),
              (true_xy, heading, sc.dist, sc.dphi))
    if odometry:
        ekf = (swarm.motion_noise_std_m ** 2, loc.heading_process_std_rad ** 2, loc.encoder_distance_std_m,
               loc.encoder_heading_std_rad, loc.compass_std_rad, loc.fix_std_m,
               loc.fix_distance_m if model == "odometry+boundary-fix" else -1.0, xmin, xmax, ymin, ymax)
        mean, cov = sc.take(state.mean.shape), sc.take(state.cov.shape)
        waited = kernels.motion_step(*motion, (fused, ekf, state.mean, state.cov, mean, cov))
        if not fused:
            kernels.odometry_ekf_step(state.mean, state.cov, active, sc.dist, sc.dphi, heading, true_xy, normals, ekf,
                                      mean, cov)
    else:
        waited = kernels.motion_step(*motion, kernels.NO_ESTIMATOR)
        if model == "rssi":
            mean, cov = sc.take(state.mean.shape), sc.take(state.cov.shape)
            mean[...], cov[...] = state.mean, state.cov
            tx = world.domain.transmitters
            tx_pos = np.array([t.position_m for t in tx], dtype=float)
            tx_scale = np.array([t.gain * t.power for t in tx], dtype=float)
            r = np.linalg.norm(true_xy[:, None, :] - tx_pos[None], axis=-1)
            if counter:
                n_vel, n_signal = normals[:, 2:4], normals[:, 4:]
            else:
                n_signal = rng.standard_normal((n, len(tx)))
                n_vel = rng.standard_normal((n, 2))
            z_signal = tx_scale * r ** (-loc.rssi_alpha) + loc.rssi_std * n_signal
            moving = (sc.dist > 0)[:, None]
            vel = np.where(moving, swarm.speed_mps * np.column_stack([np.cos(heading), np.sin(heading)]), 0.0)
            z_vel = vel + loc.velocity_std_mps * n_vel
            kernels.rssi_ekf_step(mean, cov, active, sc.dist > 0, z_signal, z_vel, tx_pos, tx_scale, loc.rssi_alpha,
                                  dt, swarm.motion_noise_std_m ** 2, loc.velocity_process_std_mps ** 2,
                                  (loc.rssi_filter_std or loc.rssi_std) ** 2, loc.velocity_std_mps ** 2)
        else:
            fresh = true_xy + loc.exact_std_m * (normals[:, 2:4] if counter else rng.standard_normal((n, 2)))
            mean, cov = np.where(active[:, None], fresh, state.mean), state.cov
    return replace(state, t_s=(state.step + 1) * dt, step=state.step + 1, true_xy=true_xy, heading=heading,
                   mean=mean, cov=cov, active=active, waited=int(waited))


def sort_by_cell(state: SwarmState, world: World, *, scratch: _Scratch | None = None) -> SwarmState:
    """The same swarm with its robots stored in cell-list order (ids kept in ``state.robot``).

    Neighbours then sit close in memory, which keeps large swarms cache-friendly. With NumPy's
    stream the results depend on the storage order through the order avoidance headings are
    drawn; with a counter-based stream they do not depend on it at all.
    """
    n = state.true_xy.shape[0]
    sc = scratch or _Scratch(world, n)
    _cell_list(state, world, sc)

    def take(a):  # C order, so that the reshapes are views of the arrays
        a, out = np.ascontiguousarray(a), np.empty(a.shape, a.dtype)
        kernels.gather_rows(sc.order, a.reshape(n, -1), out.reshape(n, -1))
        return out

    return replace(state, robot=take(state.robot), true_xy=take(state.true_xy), heading=take(state.heading),
                   mean=take(state.mean), cov=take(state.cov), active=take(state.active),
                   lost_at_s=take(state.lost_at_s))


def _cell_list(state: SwarmState, world: World, sc: _Scratch) -> None:
    """``sc``'s cell list of the robots' true positions (:func:`kernels.build_cell_list`)."""
    x0, _, y0, _ = world.domain.bounds_m
    kernels.build_cell_list(state.true_xy, x0, y0, world.cell_m, world.ncx, world.ncy, sc.start, sc.order, sc.spos,
                            sc.cell, numba.get_num_threads())


@dataclass(frozen=True, eq=False)
class Simulation:
    """Result of :func:`simulate`: the recorded ``log`` (a PoseLog, or the PoseLogFile it was
    streamed to), the ``final_state``, the number of ``steps`` of ``dt_s`` seconds, and the
    wall-clock time of the loop, s."""

    log: PoseLog | PoseLogFile
    final_state: SwarmState
    steps: int
    dt_s: float
    wall_s: float

    def summary(self) -> dict:
        """The ``simulation`` section of ``summary.json``: errors (m), NEES, final sigma (m), throughput
        (the log read chunk by chunk)."""
        log = self.log
        t_end, end_sigma, end_n, err_sum, err_max, nees_sum = -math.inf, 0.0, 0, 0.0, 0.0, 0.0
        for c in log.chunks():
            if not len(c):
                continue
            t, sigma = c["t"], np.sqrt(0.5 * (c["cxx"] + c["cyy"]))
            if t.max() > t_end:
                t_end, end_sigma, end_n = float(t.max()), 0.0, 0
            at = t == t_end
            end_sigma, end_n = end_sigma + float(sigma[at].sum()), end_n + int(at.sum())
            if log.has_truth:
                err = np.linalg.norm(c.errors(), axis=1)
                err_sum += float(err.sum())
                err_max = max(err_max, float(err.max()))
                nees_sum += float(c.nees().sum())
        out = {"robots": int(self.final_state.robot.size), "samples": len(log), "duration_s": t_end}
        if log.has_truth:
            out.update(mean_error_m=err_sum / len(log), max_error_m=err_max, mean_nees=nees_sum / len(log))
        out.update(final_mean_sigma_m=end_sigma / end_n, wall_s=round(self.wall_s, 3),
                   robot_steps_per_s=float(self.final_state.robot.size * self.steps / max(self.wall_s, 1e-9)))
        return out


def simulate(domain: Domain, swarm: SwarmConfig, loc: LocalizationConfig, *,
             rng: np.random.Generator | int | None = None, progress=None, poses_path=None) -> Simulation:
    """Run the swarm for ``swarm.duration_s`` and return the recorded PoseLog and the final state.

    Every ``record_every_s`` each active robot records (t, estimated mean, covariance, true
    position); t = 0 (the accurate start) is recorded too. With ``poses_path`` the samples are
    streamed to that Parquet file as they are recorded (:class:`~swarmmap.poselog.PoseLogWriter`,
    written atomically when the run ends) and the result's log is the file: memory then does not
    grow with the run's duration. ``progress(task, fraction)`` is called about a hundred times.
    RSSI localization refuses transmitter layouts it cannot observe
    (:meth:`~swarmmap.domains.domain.Domain.check_transmitters`).

    Examples
    --------
    Ten robots with odometry in the two-obstacle domain for 4 s, recorded every 0.4 s:

    >>> from swarmmap.domains import builtin
    >>> from swarmmap.sim import LocalizationConfig, SwarmConfig, simulate
    >>> sim = simulate(builtin("two-obstacles"), SwarmConfig(robots=10, duration_s=4.0), LocalizationConfig(), rng=7)
    >>> len(sim.log), float(sim.log["t"].max())
    (110, 4.0)
    """
    rng = np.random.default_rng(rng)
    if loc.model == "rssi":
        domain.check_transmitters()
    t0 = time.perf_counter()
    world = World.build(domain, swarm)
    state = init_state(world, swarm, loc, rng)
    n_steps = swarm.steps
    every = max(1, int(round(swarm.record_every_s / swarm.dt_s)))
    sc = _Scratch(world, swarm.robots)
    frames: list[PoseLog] = []
    with contextlib.ExitStack() as stack:
        if swarm.robots < PARALLEL_MIN_ROBOTS:
            stack.callback(numba.set_num_threads, numba.get_num_threads())
            numba.set_num_threads(1)
        sink = stack.enter_context(PoseLogWriter(poses_path)) if poses_path is not None else None
        record = frames.append if sink is None else sink.append
        record(_frame(state))
        tick = max(1, n_steps // 100)
        for k in range(n_steps):
            if k % 16 == 0:
                state = sort_by_cell(state, world, scratch=sc)
            new = step(state, world, swarm, loc, rng, scratch=sc)
            sc.recycle(state, new)  # the next step writes into this one's arrays
            state = new
            if (k + 1) % every == 0 or k + 1 == n_steps:
                record(_frame(state))
            if progress is not None and (k % tick == 0 or k + 1 == n_steps):
                progress("simulate", (k + 1) / n_steps)
        log = PoseLog.concat(frames) if sink is None else sink.close()
    return Simulation(log=log, final_state=state, steps=n_steps, dt_s=swarm.dt_s, wall_s=time.perf_counter() - t0)


def _frame(state: SwarmState) -> PoseLog:
    """The PoseLog rows of the robots live at ``state.t_s``, in increasing robot id."""
    n = state.robot.size
    ids, cols = np.empty(n, np.int64), np.empty((7, n))
    k = kernels.record_frame(state.robot, state.active, state.lost_at_s, state.t_s, state.mean, state.cov,
                             state.true_xy, np.empty(n, np.int64), ids, cols)
    x, y, cxx, cxy, cyy, true_x, true_y = cols[:, :k]
    return PoseLog.from_arrays(robot=ids[:k], t=np.full(k, state.t_s), x=x, y=y, cxx=cxx, cxy=cxy, cyy=cyy,
                               true_x=true_x, true_y=true_y)
