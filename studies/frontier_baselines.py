"""Chapter 7's strategies against the strong frontier baselines on generated environments nobody tuned for.

Every strategy (Lévy, information-driven Lévy, nearest frontier, Burgard's coordinated frontiers,
explore_lite's frontier cost) on generated caves (16 m x 16 m, 5 robots, 300 s) and offices
(24 m x 18 m, 8 robots, 600 s), seeds 101-103 and 201-203 (the strategies' tests use hand-built
corridors only, so nothing here was tuned on), the thesis's occupancy model and 2 m broadcast
range, two exploration seeds each. Per family and strategy, medians over the runs: time to 90 % union coverage
(runs that never reach it count as later than every run that does), the union coverage at 1/4 T
and at T, each robot's path length, the bytes exchanged per robot per second, the union map's
balanced accuracy and occupied IoU against the truth, and wall seconds per run. This is a reduced
form of issue 39's bed (30 environments, 16-90 m, 5 seeds), which is not built yet.
"""
from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

import numpy as np

STRATEGIES = ("levy", "mi-levy", "frontier-nearest", "frontier-coordinated", "frontier-cost")
FAMILIES = {"cave": ((16.0, 16.0), 5, 300.0, (101, 102, 103)), "office": ((24.0, 18.0), 8, 600.0, (201, 202, 203))}
"""family -> (size m, robots, duration s, domain seeds)."""


def one(task) -> dict:
    """One run: (family, domain seed, strategy, exploration seed) -> its figures."""
    from swarmmap import domains as dm
    from swarmmap.explore import CommunicationConfig, ExplorationConfig, explore
    from swarmmap.explore.summary import assess, exploration_summary

    family, dseed, strategy, seed = task
    size, robots, duration, _ = FAMILIES[family]
    domain = dm.generate(family, seed=dseed, size_m=size)
    cfg = ExplorationConfig(strategy=strategy, robots=robots, duration_s=duration)
    t0 = time.perf_counter()
    r = explore(domain, exploration=cfg, communication=CommunicationConfig(broadcast_range_m=2.0), rng=seed)
    wall = time.perf_counter() - t0
    s = exploration_summary(r, assess(r, domain), cfg, domain=domain)
    quarter = int(np.searchsorted(r.times_s, duration / 4))
    return {"family": family, "strategy": strategy, "t90": s["time_to_90pct_coverage_s"],
            "cov_quarter": float(r.coverage_union[quarter]), "cov_final": s["coverage_union_final"],
            "path_m": s["path_m_mean"], "bytes_per_robot_s": s["bytes_per_robot_s"],
            "balanced": s["map_accuracy"]["union"]["balanced_accuracy"],
            "iou": s["map_accuracy"]["union"]["iou_occupied"], "wall_s": wall}


def _median_time(values, duration: float) -> str:
    """The median time to 90 %, a run that never got there ranked after every run that did."""
    ranked = sorted(np.inf if v is None else v for v in values)
    m = ranked[(len(ranked) - 1) // 2] if len(ranked) % 2 else 0.5 * (ranked[len(ranked) // 2 - 1] + ranked[len(ranked) // 2])
    return f"> {duration:.0f}" if np.isinf(m) else f"{m:.0f}"


def main(argv=None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seeds", type=int, nargs="*", default=[1, 2])
    args = ap.parse_args(argv)
    tasks = [(f, d, s, seed) for f, (*_, dseeds) in FAMILIES.items() for d in dseeds for s in STRATEGIES
             for seed in args.seeds]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers, mp_context=get_context("spawn")) as pool:
        rows = list(pool.map(one, tasks))
    print(f"{'family':8s} {'strategy':22s} {'t90 s':>7s} {'cov T/4':>8s} {'cov T':>6s} {'path m':>7s} "
          f"{'B/robot/s':>10s} {'bal. acc.':>9s} {'IoU occ.':>8s} {'wall s':>7s}   (medians of {len(tasks) // (len(FAMILIES) * len(STRATEGIES))} runs)")
    for family in FAMILIES:
        for strategy in STRATEGIES:
            mine = [r for r in rows if r["family"] == family and r["strategy"] == strategy]
            med = {k: float(np.median([r[k] for r in mine])) for k in
                   ("cov_quarter", "cov_final", "path_m", "bytes_per_robot_s", "balanced", "iou", "wall_s")}
            print(f"{family:8s} {strategy:22s} {_median_time([r['t90'] for r in mine], FAMILIES[family][2]):>7s} "
                  f"{med['cov_quarter']:8.3f} {med['cov_final']:6.3f} {med['path_m']:7.1f} "
                  f"{med['bytes_per_robot_s']:10.0f} {med['balanced']:9.3f} {med['iou']:8.3f} {med['wall_s']:7.1f}")
    print(f"{len(tasks)} runs on {args.workers} workers in {time.perf_counter() - t0:.0f} s")
    return rows


if __name__ == "__main__":
    main()
