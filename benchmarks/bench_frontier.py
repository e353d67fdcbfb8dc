"""Chapter 7's frontier strategies against Lévy walks' wall time: 20 robots on a generated 40 m x 30 m office.

Every strategy explores the same office (``swarmmap.domains.generate("office", seed=7)``, 0.05 m
cells, the thesis's occupancy model, 2 m broadcast range) from the same start for ``--seconds``
simulated seconds; after one short run each that compiles the kernels, every strategy is timed
once per round in this process, ``--repeats`` rounds, and each one's best time is kept. Lévy walks
are the reference: they pay for the lidar, the map updates, the exchanges and the metrics, which
every strategy shares, and plan nothing. Issue 39's goal: every frontier strategy within 1.5x of Lévy's wall time.
"""
from __future__ import annotations

import argparse
import time

STRATEGIES = ("levy", "mi-levy", "frontier-nearest", "frontier-coordinated", "frontier-cost")


def timings(*, seconds: float = 300.0, robots: int = 20, repeats: int = 3, seed: int = 7) -> dict:
    """Strategy -> (best wall s over ``repeats``, union coverage at the end)."""
    from swarmmap import domains as dm
    from swarmmap.explore import ExplorationConfig, explore

    d = dm.generate("office", seed=seed, size_m=(40.0, 30.0))
    best, coverage = dict.fromkeys(STRATEGIES, float("inf")), {}
    for strategy in STRATEGIES:
        explore(d, exploration=ExplorationConfig(strategy=strategy, robots=robots, duration_s=5.0), rng=1)
    for _ in range(repeats):  # rounds over every strategy, so that a slower spell of the machine hits all
        for strategy in STRATEGIES:
            t0 = time.perf_counter()
            r = explore(d, exploration=ExplorationConfig(strategy=strategy, robots=robots, duration_s=seconds), rng=1)
            best[strategy] = min(best[strategy], time.perf_counter() - t0)
            coverage[strategy] = float(r.coverage_union[-1])
    return {s: (best[s], coverage[s]) for s in STRATEGIES}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=300.0, help="simulated seconds per run")
    ap.add_argument("--repeats", type=int, default=3, help="timed rounds over every strategy (the best of each is kept)")
    args = ap.parse_args(argv)
    t = timings(seconds=args.seconds, repeats=args.repeats)
    levy = t["levy"][0]
    for strategy, (wall, cov) in t.items():
        print(f"{strategy:22s} {wall:6.2f} s  {wall / levy:4.2f}x Lévy's (goal <= 1.5x for the frontier strategies)  "
              f"union coverage {cov:.3f}")
    return t


if __name__ == "__main__":
    main()
