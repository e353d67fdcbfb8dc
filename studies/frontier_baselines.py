"""Chapter 7's strategies against the strong frontier baselines on generated environments nobody tuned for.

Every strategy (Lévy, information-driven Lévy, nearest frontier, Burgard's coordinated frontiers,
explore_lite's frontier cost) on generated caves (16 m x 16 m, 5 and 10 robots, 300 s) and offices
(24 m x 18 m, 8 and 16 robots, 600 s), seeds 101-103 and 201-203 (the strategies' tests use
hand-built corridors only, so nothing here was tuned on), the thesis's occupancy model and 2 m
broadcast range, two exploration seeds each. Per family, swarm size and strategy, the median over
the runs with its 25-75 % interval: time to 90 % union coverage (runs that never reach it count as
later than every run that does), the union coverage at 1/4 T and at T; medians of each robot's
path length, the bytes exchanged per robot per second, the union map's balanced accuracy and
occupied IoU against the truth, and wall seconds per run. Then the verdict per family and size:
the strategy first to 90 % (by median; the most covered at T where none gets there), at what bytes
and map accuracy, and where information-driven Lévy stands. A reduced form of issue 39's bed
(``swarmmap sweep ch7-frontier-bed``: 30 environments, 16-60 m, 5 seeds).
"""
from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

import numpy as np

STRATEGIES = ("levy", "mi-levy", "frontier-nearest", "frontier-coordinated", "frontier-cost")
FAMILIES = {"cave": ((16.0, 16.0), (5, 10), 300.0, (101, 102, 103)),
            "office": ((24.0, 18.0), (8, 16), 600.0, (201, 202, 203))}
"""family -> (size m, swarm sizes, duration s, domain seeds)."""


def one(task) -> dict:
    """One run: (family, robots, domain seed, strategy, exploration seed) -> its figures."""
    from swarmmap import domains as dm
    from swarmmap.explore import CommunicationConfig, ExplorationConfig, explore
    from swarmmap.explore.summary import assess, exploration_summary

    family, robots, dseed, strategy, seed = task
    size, _, duration, _ = FAMILIES[family]
    domain = dm.generate(family, seed=dseed, size_m=size)
    cfg = ExplorationConfig(strategy=strategy, robots=robots, duration_s=duration)
    t0 = time.perf_counter()
    r = explore(domain, exploration=cfg, communication=CommunicationConfig(broadcast_range_m=2.0), rng=seed)
    wall = time.perf_counter() - t0
    s = exploration_summary(r, assess(r, domain), cfg, domain=domain)
    quarter = int(np.searchsorted(r.times_s, duration / 4))
    return {"family": family, "robots": robots, "strategy": strategy, "t90": s["time_to_90pct_coverage_s"],
            "cov_quarter": float(r.coverage_union[quarter]), "cov_final": s["coverage_union_final"],
            "path_m": s["path_m_mean"], "bytes_per_robot_s": s["bytes_per_robot_s"],
            "balanced": s["map_accuracy"]["union"]["balanced_accuracy"],
            "iou": s["map_accuracy"]["union"]["iou_occupied"], "wall_s": wall}


def _quantile_time(values, q: float) -> float:
    """The q-quantile of times to 90 %, a run that never got there (None) ranked after every run that
    did (inf where the quantile falls among those)."""
    ranked = np.sort([np.inf if v is None else v for v in values])
    pos = q * (len(ranked) - 1)
    lo, hi = ranked[int(np.floor(pos))], ranked[int(np.ceil(pos))]
    return float(lo + (pos - np.floor(pos)) * (hi - lo)) if np.isfinite(hi) else (float(lo) if pos == np.floor(pos) else np.inf)


def _median_time(values, duration: float) -> str:
    """The median time to 90 %, a run that never got there ranked after every run that did."""
    m = _quantile_time(values, 0.5)
    return f"> {duration:.0f}" if np.isinf(m) else f"{m:.0f}"


def _interval(values, duration: float) -> str:
    """The median and 25-75 % interval of times to 90 % as text ("> T" where a run never got there)."""
    shown = [f"> {duration:.0f}" if np.isinf(v) else f"{v:.0f}" for v in (_quantile_time(values, q) for q in (0.5, 0.25, 0.75))]
    return f"{shown[0]} [{shown[1]}, {shown[2]}]"


def verdict(rows: list[dict], duration: float) -> str:
    """Which strategy of ``rows`` (one family and swarm size) reaches 90 % first by median time (the
    most covered at T where none does), at what bytes and balanced accuracy, and where
    information-driven Lévy stands."""
    by = {s: [r for r in rows if r["strategy"] == s] for s in dict.fromkeys(r["strategy"] for r in rows)}
    t = {s: _quantile_time([r["t90"] for r in v], 0.5) for s, v in by.items()}
    cov = {s: float(np.median([r["cov_final"] for r in v])) for s, v in by.items()}
    reached = {s: v for s, v in t.items() if np.isfinite(v)}
    best = min(reached, key=reached.get) if reached else max(cov, key=cov.get)
    med = lambda s, k: float(np.median([r[k] for r in by[s]]))  # noqa: E731
    how = f"reaches 90 % first ({t[best]:.0f} s)" if reached else f"covers most at T ({cov[best]:.3f}; none reaches 90 %)"
    line = (f"{best} {how}, at {med(best, 'bytes_per_robot_s'):.0f} B per robot per s, balanced accuracy "
            f"{med(best, 'balanced'):.3f}")
    if best != "mi-levy" and "mi-levy" in by:
        rank = sorted(by, key=lambda s: (t[s], -cov[s])).index("mi-levy") + 1
        line += (f"; information-driven Lévy ranks {rank} of {len(by)} ({_median_time([r['t90'] for r in by['mi-levy']], duration)} s,"
                 f" coverage {cov['mi-levy']:.3f})")
    return line


def main(argv=None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seeds", type=int, nargs="*", default=[1, 2])
    args = ap.parse_args(argv)
    tasks = [(f, n, d, s, seed) for f, (_, sizes, _, dseeds) in FAMILIES.items() for n in sizes for d in dseeds
             for s in STRATEGIES for seed in args.seeds]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers, mp_context=get_context("spawn")) as pool:
        rows = list(pool.map(one, tasks))
    runs = len(args.seeds) * len(FAMILIES["cave"][3])
    print(f"{'family':8s} {'N':>3s} {'strategy':22s} {'t90 s [25 %, 75 %]':>19s} {'cov T/4':>8s} {'cov T [25 %, 75 %]':>21s} "
          f"{'path m':>7s} {'B/robot/s':>10s} {'bal. acc.':>9s} {'IoU occ.':>8s} {'wall s':>7s}   (medians of {runs} runs)")
    verdicts = []
    for family, (_, sizes, duration, _) in FAMILIES.items():
        for n in sizes:
            here = [r for r in rows if r["family"] == family and r["robots"] == n]
            for strategy in STRATEGIES:
                mine = [r for r in here if r["strategy"] == strategy]
                med = {k: float(np.median([r[k] for r in mine])) for k in
                       ("cov_quarter", "cov_final", "path_m", "bytes_per_robot_s", "balanced", "iou", "wall_s")}
                lo, hi = np.quantile([r["cov_final"] for r in mine], [0.25, 0.75])
                print(f"{family:8s} {n:3d} {strategy:22s} {_interval([r['t90'] for r in mine], duration):>19s} "
                      f"{med['cov_quarter']:8.3f} {med['cov_final']:6.3f} [{lo:.3f}, {hi:.3f}] {med['path_m']:7.1f} "
                      f"{med['bytes_per_robot_s']:10.0f} {med['balanced']:9.3f} {med['iou']:8.3f} {med['wall_s']:7.1f}")
            verdicts.append(f"{family}, {n} robots: {verdict(here, duration)}")
    print("\nverdicts (medians of the runs above):")
    for v in verdicts:
        print(f"  {v}")
    print(f"{len(tasks)} runs on {args.workers} workers in {time.perf_counter() - t0:.0f} s")
    return rows


if __name__ == "__main__":
    main()
