"""Sweep throughput: trials per second with 1 and 2 Dask workers, and the per-trial overhead.

A sweep of 24 short trials (``swarmmap run`` on the one-obstacle domain: 10 robots, 10 s, the
metric map) runs on a ``LocalCluster`` of 1 and of 2 worker processes (goal: 2 workers at least
1.8x the trials per second of 1), once on a cluster already started and warmed (the throughput a
long sweep sees) and once with the cluster's start included (what this short sweep costs end to
end); the per-trial overhead is the mean wall time of
``swarmmap.sweep.run_trial`` (scenario building, a staged run directory, the flattened summary)
minus that of calling ``pipeline.run_scenario`` on the same scenarios directly (goal under 0.1 s).
"""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

BASE = """name = "tiny"
seed = 1
[domain]
builtin = "one-obstacle"
[swarm]
robots = 10
duration_s = 10.0
[mapping]
methods = ["metric"]
"""
SWEEP = """command = "run"
scenario = "base.toml"
seeds = 6
seed = 3
[grid]
"swarm.robots" = [10, 12, 14, 16]
"""


def main(argv=None):
    from dask.distributed import Client, LocalCluster

    from swarmmap.io.rundir import run_directory
    from swarmmap.pipeline import run_scenario
    from swarmmap.sweep import load_sweep, run_sweep, run_trial, scenario_for, trials

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "base.toml").write_text(BASE)
        (tmp / "s.toml").write_text(SWEEP)
        sweep = load_sweep(tmp / "s.toml")
        rate, started, start_s = {}, {}, {}
        for workers in (1, 2):
            t0 = time.perf_counter()
            s = run_sweep(sweep, tmp / f"w{workers}", workers=workers)
            rate[workers] = s["trials"] / (time.perf_counter() - t0)
            # the same on a started, warmed cluster: the throughput a long sweep sees
            t0 = time.perf_counter()
            with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0") as c, \
                    Client(c) as client:
                client.run(run_trial, sweep, trials(sweep)[0])  # every worker imports and compiles once
                start_s[workers] = time.perf_counter() - t0
                t0 = time.perf_counter()
                s = run_sweep(sweep, tmp / f"started{workers}", scheduler=c.scheduler_address)
                started[workers] = s["trials"] / (time.perf_counter() - t0)
        some = trials(sweep)[:8]
        run_trial(sweep, some[0])  # warm
        t0 = time.perf_counter()
        for t in some:
            run_trial(sweep, t)
        wrapped = (time.perf_counter() - t0) / len(some)
        t0 = time.perf_counter()
        for k, t in enumerate(some):
            with run_directory(tmp / f"direct{k}") as w:
                run_scenario(scenario_for(sweep, t), w, map_=True)
        direct = (time.perf_counter() - t0) / len(some)
    print(f"sweep of {s['trials']} short trials on a started cluster: {started[1]:.2f} trials/s with 1 worker, "
          f"{started[2]:.2f} with 2 ({started[2] / started[1]:.2f}x, goal >= 1.8x); with each LocalCluster's start "
          f"({start_s[1]:.1f} s and {start_s[2]:.1f} s to start and warm) included: {rate[1]:.2f} and {rate[2]:.2f} "
          f"({rate[2] / rate[1]:.2f}x); per-trial overhead "
          f"{wrapped - direct:+.3f} s ({wrapped:.2f} s through run_trial, {direct:.2f} s calling run_scenario; "
          "goal < 0.1 s)")


if __name__ == "__main__":
    main()
