"""Thesis reproduction, 10 seeds each, thesis parameters.

* Chapter 5 (Figs. 5.6, 4.9-4.10): Type II odometry, N = 50, T = 160 s, on one- to four-obstacles:
  how often the H1 arrows equal the true obstacle count (goal: at least 9 of 10 seeds).
* Chapter 6 (Figs. 6.6-6.7): RSSI, N = 50, T = 300 s, robots starting near one wall, on the five
  2 m domains: the mean metric-map error (fraction of misclassified cells; thesis 5-8 %, goal <= 0.05).
"""
from __future__ import annotations

import sys
import time

import numpy as np

from swarmmap import domains as dm
from swarmmap.grid import GridGeometry
from swarmmap.maps.stage import MappingConfig, make_maps
from swarmmap.sim import LocalizationConfig, SwarmConfig, simulate

SEEDS = range(10)


def _map(log, d, model, cfg=MappingConfig(methods=("metric",))):
    """The section-5.4.1 barcode and the metric map's error of one run (score by localization ``model``)."""
    grid = GridGeometry.covering(d.origin_m, d.size_m, cfg.resolution_m)
    maps = make_maps(log, grid, cfg, localization_model=model, truth=d.rasterize(grid))
    return maps.persistence, maps.metric["mae"]


def _outside(log, d) -> float:
    """The fraction of the PoseLog's estimated positions outside the domain (drift at the walls)."""
    grid = GridGeometry.covering(d.origin_m, d.size_m, 0.02)
    return float(1.0 - grid.to_index(log.means, outside="mask")[2].mean())


def chapter5(seeds=SEEDS):
    rows = []
    swarm = SwarmConfig(robots=50, duration_s=160.0)
    for name in ("one-obstacle", "two-obstacles", "three-obstacles", "four-obstacles"):
        d = dm.builtin(name)
        truth = d.topology().betti1
        hits, deltas, outside = 0, [], []
        for seed in seeds:
            log = simulate(d, swarm, LocalizationConfig(model="odometry"), rng=np.random.default_rng(seed)).log
            outside.append(_outside(log, d))
            pers, _ = _map(log, d, "odometry")
            hits += pers.betti(1) == truth and pers.betti(0) == 1
            deltas.append(pers.delta_opt)
        rows.append({"domain": name, "true_b1": truth, "correct": hits, "runs": len(seeds),
                     "delta_opt_mean": float(np.mean(deltas)), "outside_max": max(outside)})
    return rows


def chapter6(seeds=SEEDS):
    rows = []
    swarm = SwarmConfig(robots=50, duration_s=300.0, start="wall")
    for name in ("empty", "one-obstacle", "two-obstacles", "three-obstacles", "four-obstacles"):
        d = dm.builtin(name)
        maes, correct = [], 0
        for seed in seeds:
            log = simulate(d, swarm, LocalizationConfig(model="rssi"), rng=np.random.default_rng(seed)).log
            pers, mae = _map(log, d, "rssi")
            maes.append(mae)
            correct += pers.betti(1) == d.topology().betti1
        rows.append({"domain": name, "mae_mean": float(np.mean(maes)), "mae_max": float(np.max(maes)),
                     "correct_b1": correct, "runs": len(seeds)})
    return rows


def main(seeds=SEEDS):
    from rich.console import Console
    from rich.table import Table

    t0 = time.perf_counter()
    c5 = chapter5(seeds)
    t = Table(title="chapter 5: Type II odometry, N = 50, T = 160 s: H1 arrows = true obstacles")
    for col in ("domain", "true b1", "correct seeds", "mean delta_opt", "max samples outside the domain"):
        t.add_column(col, justify="right")
    for r in c5:
        t.add_row(r["domain"], str(r["true_b1"]), f"{r['correct']}/{r['runs']}", f"{r['delta_opt_mean']:.2f}",
                  f"{r['outside_max']:.1%}")
    Console(width=150).print(t)
    c6 = chapter6(seeds)
    t = Table(title="chapter 6: RSSI, N = 50, T = 300 s: metric map error (thesis 5-8 %)")
    for col in ("domain", "mean MAE", "max MAE", "b1 correct"):
        t.add_column(col, justify="right")
    for r in c6:
        t.add_row(r["domain"], f"{r['mae_mean']:.4f}", f"{r['mae_max']:.4f}", f"{r['correct_b1']}/{r['runs']}")
    Console(width=150).print(t)
    mean_mae = float(np.mean([r["mae_mean"] for r in c6]))
    ok5 = all(r["correct"] >= 9 for r in c5)
    print(f"chapter 5 goal (>= 9/10 on every domain): {'met' if ok5 else 'NOT met'}; "
          f"chapter 6 mean MAE over the five domains: {mean_mae:.4f} (goal <= 0.05: {'met' if mean_mae <= 0.05 else 'NOT met'}); "
          f"{time.perf_counter() - t0:.0f} s")
    return c5, c6


if __name__ == "__main__":
    main(range(int(sys.argv[1])) if len(sys.argv) > 1 else SEEDS)
