"""The fast evidence path (``[mapping] evidence = "fast"``) against the exact one, map for map.

On the thesis's Fig. 6.8 (complex-20m, 200 robots, 1200 s, RSSI, 0.02 m cells, seeds 1-3), on a
bed of random 2 m domains under each localization model (:mod:`studies.counting`'s generator and
settings, its own seeds), and on random logs nobody tuned for (random sigmas from half a cell
to 20 cells, random correlations): the largest |p_f difference|, whether the counts (the default
rule) and the segmentation agree, the metric-error difference, the share of samples the fast path
integrated approximately, and both mapping times. The acceptance: p_f within 1e-3, the same counts,
metric error within 0.002.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from swarmmap import domains as dm  # noqa: E402
from swarmmap.domains.testbed import random_domain  # noqa: E402
from swarmmap.grid import GridGeometry  # noqa: E402
from swarmmap.maps import cells, evidence  # noqa: E402
from swarmmap.maps.stage import MappingConfig, make_maps  # noqa: E402
from swarmmap.poselog import PoseLog  # noqa: E402
from swarmmap.sim import LocalizationConfig, SwarmConfig, simulate  # noqa: E402

import counting  # noqa: E402


def fast_share(log: PoseLog, grid: GridGeometry) -> float:
    """The share of samples the fast path integrates by the midpoint rule (cells._accumulate's test)."""
    cxx, cxy, cyy = log["cxx"], log["cxy"], log["cyy"]
    r = cxy / np.sqrt(cxx * cyy)
    lam = 0.5 * (cxx + cyy) - np.sqrt(0.25 * (cxx - cyy) ** 2 + cxy ** 2)
    fast = (np.abs(r) >= 1e-12) & (np.abs(r) < 0.9) & (lam >= (cells.FAST_CELLS * max(grid.cell_m)) ** 2)
    return float(fast.mean())


def compare(log, grid, *, model, truth=None) -> dict:
    """Both paths on one log: the figures the acceptance names."""
    out = {"samples": len(log), "fast_share": fast_share(log, grid)}
    maps = {}
    for method in ("exact", "fast"):
        t0 = time.perf_counter()
        maps[method] = make_maps(log, grid, MappingConfig(resolution_m=min(grid.cell_m), evidence=method,
                                                          methods=("metric",) if truth is not None else ()),
                                 localization_model=model, truth=truth)
        out[f"{method}_s"] = time.perf_counter() - t0
    e, f = maps["exact"], maps["fast"]
    out["max_dp"] = float(np.abs(e.evidence.p_free - f.evidence.p_free).max())
    out["counts"] = ((e.count.betti0, e.count.betti1), (f.count.betti0, f.count.betti1))
    out["same_segmentation"] = bool(np.array_equal(e.occupied, f.occupied))
    if truth is not None:
        out["dmae"] = abs(e.metric["mae"] - f.metric["mae"])
    return out


def fig68(seeds=(1, 2, 3)) -> list[dict]:
    d = dm.builtin("complex-20m")
    grid = GridGeometry.covering(d.origin_m, d.size_m, 0.02)
    rows = []
    for seed in seeds:
        sim = simulate(d, SwarmConfig(robots=200, duration_s=1200.0, start="boundary"),
                       LocalizationConfig(model="rssi"), rng=seed)
        rows.append({"case": f"Fig. 6.8 seed {seed}", **compare(sim.log, grid, model="rssi", truth=d.rasterize(grid))})
    return rows


def bed(runs: int, seed: int) -> list[dict]:
    """Random 2 m domains (0.1-0.45 m obstacles), each localization model at 0.02 m cells."""
    rng = np.random.default_rng(seed)
    rows = []
    for k in range(runs):
        model = list(counting.MODELS)[k % len(counting.MODELS)]
        d = random_domain(rng, width_m=(0.1, 0.45)).domain
        start, duration = counting.MODELS[model]
        sim = simulate(d, SwarmConfig(robots=50, duration_s=duration, start=start), LocalizationConfig(model=model),
                       rng=int(rng.integers(2**31)))
        grid = GridGeometry.covering(d.origin_m, d.size_m, 0.02)
        rows.append({"case": f"bed {k} {model}", **compare(sim.log, grid, model=model, truth=d.rasterize(grid))})
    return rows


def random_logs(n_logs: int, seed: int) -> list[dict]:
    """Random logs on a 2 m grid of 0.02 m cells: 2,000 samples each, sigma 0.01-0.4 m (log-uniform: half a cell to 20 cells),
    correlation uniform in (-0.95, 0.95), means uniform over the grid and 5 % beyond its edge; each
    eq. 6.3 score and the sum, fast against exact in p_f (no maps: these are not floor plans)."""
    rng = np.random.default_rng(seed)
    grid = GridGeometry.covering((0, 0), (2, 2), 0.02)
    rows = []
    for k in range(n_logs):
        n = 2000
        sx, sy = np.exp(rng.uniform(np.log(0.01), np.log(0.4), (2, n)))
        r = rng.uniform(-0.95, 0.95, n)
        x, y = rng.uniform(-0.1, 2.1, (2, n))
        log = PoseLog.from_arrays(robot=np.zeros(n, int), t=np.arange(n, dtype=float), x=x, y=y, cxx=sx**2,
                                  cxy=r * sx * sy, cyy=sy**2)
        for score in ("mean-above-rho-relative", "mean-above-rho", "sum"):
            e, f = (evidence.free_probability(log, grid, score=score, method=m) for m in ("exact", "fast"))
            rows.append({"case": f"random log {k} {score}", "samples": n, "fast_share": fast_share(log, grid),
                         "max_dp": float(np.abs(e.p_free - f.p_free).max()), "counts": None,
                         "same_count": bool(np.array_equal(e.count, f.count))})
    return rows


def main(argv=None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=30, help="random-domain bed runs")
    ap.add_argument("--logs", type=int, default=10, help="random logs")
    ap.add_argument("--seed", type=int, default=37)
    ap.add_argument("--no-fig68", action="store_true")
    args = ap.parse_args(argv)
    rows = random_logs(args.logs, args.seed) + bed(args.runs, args.seed) + ([] if args.no_fig68 else fig68())
    groups = {"random logs": [r for r in rows if r["case"].startswith("random log")],
              "random-domain bed": [r for r in rows if r["case"].startswith("bed")]}
    for name, group in groups.items():  # one line per group: a page holds figures, not every run
        if group:
            same = sum(r["same_count"] if "same_count" in r else r["counts"][0] == r["counts"][1] for r in group)
            print(f"{name}: {len(group)} maps, {100 * np.mean([r['fast_share'] for r in group]):.0f} % of samples "
                  f"approximated on average, max |dp_f| {max(r['max_dp'] for r in group):.2g}, the same counts "
                  f"(or |P_i|) in {same}/{len(group)}")
    for r in rows:
        if r["case"].startswith("Fig."):
            print(f"{r['case']}: {r['samples']} samples, {100 * r['fast_share']:.0f} % approximated, max |dp_f| "
                  f"{r['max_dp']:.2g}; counts exact {r['counts'][0]} fast {r['counts'][1]}, same segmentation "
                  f"{r['same_segmentation']}, |d metric error| {r.get('dmae', float('nan')):.2g}, mapping exact "
                  f"{r['exact_s']:.1f} s fast {r['fast_s']:.1f} s")
    mapped = [r for r in rows if r.get("counts") is not None]
    print(f"worst max |dp_f| {max(r['max_dp'] for r in rows):.2g} (goal <= 1e-3); counts equal in "
          f"{sum(r['counts'][0] == r['counts'][1] for r in mapped)}/{len(mapped)} maps; worst |d metric error| "
          f"{max((r.get('dmae', 0.0) for r in mapped), default=0.0):.2g} (goal <= 0.002)")
    return rows


if __name__ == "__main__":
    main()
