"""Simulator throughput: robot-steps per second with avoidance and the odometry EKF.

Domains are empty squares scaled with N so the density stays at the thesis's (50 robots in
4 m^2); robots start uniformly. Each one-thread figure is printed beside the plain vectorised
NumPy + k-d tree reference (benchmarks/reference_sim.py) measured in the same run, and beside the
same step on every thread (the parallel motion and EKF kernels), with NumPy's stream (the default)
and with a counter-based one (``swarm.random_stream = "counter"``).
"""
from __future__ import annotations

import math
import time

import numba
import numpy as np

from swarmmap import domains as dm
from swarmmap.sim.config import LocalizationConfig, SwarmConfig
from swarmmap.sim import World, init_state, sort_by_cell, step
from swarmmap.sim.swarm import _Scratch

from reference_sim import reference_step

SIZES = (100, 1_000, 10_000, 100_000)


def _time(fn, budget_s: float, min_reps: int = 3) -> float:
    reps, t0 = 0, time.perf_counter()
    while reps < min_reps or time.perf_counter() - t0 < budget_s:
        fn()
        reps += 1
    return (time.perf_counter() - t0) / reps


def _stepper(world, swarm, loc, state, rng):
    """One step of :func:`swarmmap.sim.simulate`'s loop (the cell sort every 16 steps, the work
    arrays reused) as a function of no arguments."""
    sc = _Scratch(world, swarm.robots)
    box = {"state": state, "k": 0}

    def fn():
        if box["k"] % 16 == 0:
            box["state"] = sort_by_cell(box["state"], world, scratch=sc)
        new = step(box["state"], world, swarm, loc, rng, scratch=sc)
        sc.recycle(box["state"], new)
        box["state"] = new
        box["k"] += 1

    return fn


def _threads_ratio(fn, budget_s: float, bursts: int = 8) -> tuple[float, float]:
    """The fastest time of ``fn`` on one thread and on every thread, in bursts that alternate
    between the two, so that a neighbour's load on this machine falls on both alike."""
    best = {1: math.inf, 0: math.inf}
    for _ in range(bursts):
        for threads in (1, 0):
            numba.set_num_threads(threads or numba.config.NUMBA_NUM_THREADS)
            best[threads] = min(best[threads], _time(fn, budget_s / (2 * bursts)))
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return best[1], best[0]


def run(sizes=SIZES, budget_s: float = 3.0) -> list[dict]:
    rows = []
    for n in sizes:
        side = math.sqrt(n * 4.0 / 50.0)
        row = {"robots": n, "domain_m": round(side, 1), "threads": numba.config.NUMBA_NUM_THREADS}
        for stream in ("numpy", "counter"):
            swarm = SwarmConfig(robots=n, duration_s=100.0, start="uniform", random_stream=stream)
            loc = LocalizationConfig(model="odometry")
            world = World.build(dm.from_shapes((side, side)), swarm)
            _ = world.collision.coarse_clearance
            rng = np.random.default_rng(0)
            state = init_state(world, swarm, loc, rng)
            fast = _stepper(world, swarm, loc, state, rng)
            fast()  # compile
            t_one, t_all = _threads_ratio(fast, budget_s)
            prefix = "" if stream == "numpy" else "counter_"
            row.update({f"{prefix}steps_per_s": n / t_one, f"{prefix}parallel_steps_per_s": n / t_all,
                        f"{prefix}t_step_s": t_one})
        ref = {"pos": state.true_xy.copy(), "heading": state.heading.copy(), "mean": state.mean.copy(),
               "cov": state.cov.copy()}

        def slow():
            ref["pos"], ref["heading"], ref["mean"], ref["cov"] = reference_step(
                ref["pos"], ref["heading"], ref["mean"], ref["cov"], world.collision, step_m=0.04, r=0.06,
                p_turn=0.2, noise_std=swarm.motion_noise_std_m, max_retries=swarm.max_retries, rng=rng)

        numba.set_num_threads(1)
        t_ref = _time(slow, budget_s / 2)
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
        row.update(reference_steps_per_s=n / t_ref, speedup=t_ref * row["steps_per_s"] / n)
        rows.append(row)
    return rows


@numba.njit(parallel=True, cache=True)
def _independent(x, reps):
    out = np.empty(x.shape[0])
    for i in numba.prange(x.shape[0]):
        v = x[i]
        for _ in range(reps):
            v = v * 1.0000001 + 1e-9
        out[i] = v
    return out


def thread_ceiling(budget_s: float = 1.5) -> float:
    """What all threads give over one on this machine for work with no serial part and no memory
    traffic (independent arithmetic chains, one per element): the ceiling of the simulator's
    thread scaling here (a VM's cores may share a physical core, or be shared with other jobs)."""
    x = np.random.default_rng(0).random(4096)
    _independent(x, 10)
    numba.set_num_threads(1)
    t1 = _time(lambda: _independent(x, 20000), budget_s)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return t1 / _time(lambda: _independent(x, 20000), budget_s)


def exponent(rows, key="t_step_s", min_n=1000) -> float:
    """Least-squares slope of log(time per step) against log(N) for N >= min_n."""
    pts = [(math.log(r["robots"]), math.log(r[key])) for r in rows if r["robots"] >= min_n]
    x, y = np.array(pts).T
    return float(np.polyfit(x, y, 1)[0])


def main():
    from rich.console import Console
    from rich.table import Table

    rows = run()
    table = Table(title="simulator: robot-steps/s (avoidance + odometry EKF); NumPy's stream | a counter-based one")
    for col in ("robots", "domain (m)", "swarmmap, 1 thread", "numpy + k-d tree reference", "speedup",
                "all threads", "over 1 thread", "counter: 1 thread", "all threads", "over 1 thread"):
        table.add_column(col, justify="right")
    for r in rows:
        table.add_row(f"{r['robots']:,}", f"{r['domain_m']} x {r['domain_m']}", f"{r['steps_per_s']:.3g}",
                      f"{r['reference_steps_per_s']:.3g}", f"{r['speedup']:.1f}x", f"{r['parallel_steps_per_s']:.3g}",
                      f"{r['parallel_steps_per_s'] / r['steps_per_s']:.2f}x", f"{r['counter_steps_per_s']:.3g}",
                      f"{r['counter_parallel_steps_per_s']:.3g}",
                      f"{r['counter_parallel_steps_per_s'] / r['counter_steps_per_s']:.2f}x")
    Console(width=180).print(table)
    for r in rows:
        r["t_ref_s"] = r["robots"] / r["reference_steps_per_s"]
    print(f"cost exponent (time per step ~ N^k, N >= 1000): swarmmap k = {exponent(rows):.3f}, "
          f"reference k = {exponent(rows, 't_ref_s'):.3f}; goal: >= 3e6 robot-steps/s at N >= 1000, k <= 1.1; "
          f"issue 21: all {numba.config.NUMBA_NUM_THREADS} threads >= 1.8x one at 10,000 and 100,000 robots on 2 "
          "threads; each pair of figures is the fastest of bursts that alternate between the thread counts")
    print(f"this machine's ceiling: {numba.config.NUMBA_NUM_THREADS} threads give {thread_ceiling():.2f}x one on "
          "independent arithmetic (no serial part, no memory traffic)")
    return rows


if __name__ == "__main__":
    main()
