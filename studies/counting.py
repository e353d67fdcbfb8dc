"""Counting rules side by side on domains nobody tuned for, and on the thesis's domains.

A bed of random 2 m x 2 m domains (:func:`swarmmap.domains.testbed.random_domain`: 1-5 obstacles of six
kinds, 0.21-0.45 m or 0.1-0.45 m thick (the diameter of the largest inscribed disc), gaps of at
least 0.25 m) is
explored with the thesis's section-5.7 settings (50 robots, 160 s) under each localization model;
every run's section-5.4.1 barcode is counted by every rule of
:func:`swarmmap.maps.topology.count_features`. Printed: the fraction of runs counted right per rule, per
localization model and resolution, per the domain's thinnest obstacle (in final localization
sigmas), the same on the thesis's four domains, and the bed's run time.

The rules' parameters (``count_min_persistence`` = 0.35, ``count_significance`` = 0.01) were
chosen on separate tuning beds (another generator's domains and seeds, six settings); the bed here
has its own seeds (``--seed``).
"""
from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from swarmmap import domains as dm
from swarmmap.grid import GridGeometry
from swarmmap.maps.stage import MappingConfig, make_maps
from swarmmap.maps.segment import segment_obstacles
from swarmmap.sim import LocalizationConfig, SwarmConfig, simulate
from swarmmap.domains.testbed import random_domain
from swarmmap.maps.truth import visited_topology
from swarmmap.maps.topology import COUNT_RULES, count_features

MODELS = {"odometry": ("boundary", 160.0), "odometry+boundary-fix": ("boundary", 160.0), "rssi": ("wall", 300.0)}
BEDS = (("odometry", 0.02, 1.0, (0.21, 0.45)), ("odometry", 0.02, 1.0, (0.1, 0.45)),
        ("odometry+boundary-fix", 0.02, 1 / 3, (0.1, 0.45)), ("odometry+boundary-fix", 0.05, 1 / 3, (0.1, 0.45)),
        ("rssi", 0.02, 1 / 3, (0.1, 0.45)))
"""(localization model, resolution m, share of --runs, obstacle thickness range m) of each random bed: the
first is the acceptance bed (every obstacle at least 4 final Type II sigmas, 0.204 m, thick), the others
go down to 0.1 m."""


def one_run(domain, betti1: int, model: str, seed: int, *, resolution_m: float = 0.02, score: str = "auto") -> dict:
    """Simulate one run and count its barcode by every rule: {rule: counted right}, whether the free
    space the robots visited has the true topology, the final sigma."""
    start, duration = MODELS[model]
    swarm = SwarmConfig(robots=50, duration_s=duration, start=start)
    sim = simulate(domain, swarm, LocalizationConfig(model=model), rng=np.random.default_rng(seed))
    grid = GridGeometry.covering(domain.origin_m, domain.size_m, resolution_m)
    maps = make_maps(sim.log, grid, replace(MappingConfig(resolution_m=resolution_m, score=score), methods=()),
                     localization_model=model)
    out = {}
    for rule in COUNT_RULES:
        c = count_features(maps.persistence, rule=rule)
        out[rule] = c.betti0 == 1 and c.betti1 == betti1
    seen = visited_topology(sim.log, domain.rasterize(grid), grid, step_m=swarm.speed_mps * swarm.record_every_s)
    out["visited"] = seen.betti0 == 1 and seen.betti1 == betti1
    last = sim.log["t"] == sim.log["t"].max()
    out["sigma_m"] = float(np.sqrt(0.5 * (sim.log["cxx"][last] + sim.log["cyy"][last])).mean())
    return out


def bed(n: int, model: str, *, seed: int = 2026, resolution_m: float = 0.02, width_m=(0.1, 0.45),
        score: str = "auto") -> list[dict]:
    rows = []
    for k in range(n):
        r = random_domain(np.random.default_rng([seed, k, int(1000 * width_m[0])]), width_m=width_m)
        res = one_run(r.domain, r.betti1, model, seed * 1000 + k, resolution_m=resolution_m, score=score)
        rows.append({**res, "obstacles": r.betti1, "thinnest_m": min(r.widths_m)})
    return rows


def thesis(model: str = "odometry", seeds=range(10), score: str = "auto") -> list[dict]:
    rows = []
    for name in ("one-obstacle", "two-obstacles", "three-obstacles", "four-obstacles"):
        d = dm.builtin(name)
        for s in seeds:
            rows.append({**one_run(d, d.topology().betti1, model, s, score=score), "domain": name})
    return rows


DETECTION = {"odometry": 0.02, "odometry+boundary-fix": 0.05, "rssi": 0.02}
"""Localization model -> the cell size its detection limit is measured at (Type I's dotted evidence needs
coarser cells than its sigma suggests: see the bed)."""
BUDGETS = ((25, 160.0), (50, 160.0), (50, 320.0))
THICKNESS_M = (0.05, 0.1, 0.15, 0.2, 0.3)


def detection(seeds=range(5), rule: str = "noise") -> list[dict]:
    """The detection limit: one square obstacle of each thickness in the middle of the 2 m domain, for
    each localization model and robots-duration budget; the share of seeds whose barcode counts it
    (b0 = 1, b1 = 1, and the one segmented obstacle on the square) under ``rule``, and whose point-cloud
    barcode (``swarmmap run --method rips``'s default construction) counts b0 = 1, b1 = 1, with the
    final sigma."""
    rows = []
    for model, resolution in DETECTION.items():
        start = MODELS[model][0]
        for robots, duration in BUDGETS:
            for w in THICKNESS_M:
                d = dm.from_shapes((2.0, 2.0), obstacles=[[(1 - w / 2, 1 - w / 2), (1 + w / 2, 1 - w / 2),
                                                           (1 + w / 2, 1 + w / 2), (1 - w / 2, 1 + w / 2)]],
                                   transmitters=dm.thesis_transmitters(2.0), name=f"square {w:g} m")
                hits, cloud_hits, sigmas = 0, 0, []
                for seed in seeds:
                    sim = simulate(d, SwarmConfig(robots=robots, duration_s=duration, start=start),
                                   LocalizationConfig(model=model), rng=np.random.default_rng([seed, robots]))
                    grid = GridGeometry.covering(d.origin_m, d.size_m, resolution)
                    maps = make_maps(sim.log, grid, replace(MappingConfig(resolution_m=resolution), methods=("rips",)),
                                     localization_model=model, rng=np.random.default_rng([seed, robots, 1]))
                    c = count_features(maps.persistence, rule=rule)
                    cloud_hits += (maps.rips_count.betti0, maps.rips_count.betti1) == (1, 1)
                    seg = segment_obstacles(maps.evidence.p_free, c.alpha_opt)
                    truth = d.rasterize(grid)
                    located = any(((seg.labels == k) & truth).any() for k in seg.interior)
                    hits += c.betti0 == 1 and c.betti1 == 1 and located
                    last = sim.log["t"] == sim.log["t"].max()
                    sigmas.append(float(np.sqrt(0.5 * (sim.log["cxx"][last] + sim.log["cyy"][last])).mean()))
                rows.append({"model": model, "resolution_m": resolution, "robots": robots, "duration_s": duration,
                             "thickness_m": w, "sigma_m": float(np.mean(sigmas)), "counted": hits,
                             "cloud_counted": cloud_hits, "runs": len(seeds)})
    return rows


def cubical(n: int = 30, seed: int = 2026) -> list[dict]:
    """The chapter-7 path (section 7.5.2): ``n`` random domains (every obstacle 0.21-0.45 m thick)
    and the thesis's four explored by 6 lidar robots (explore-demo's settings: 0.6 m range, 90 s, maps
    of 0.05 m cells shared within 1 m); robot 0's final P counted on the cubical V-construction by
    every rule, in the thesis's model and in log-odds; and the misclassified fraction of the observed
    cells at the default rule's threshold and at the fixed threshold."""
    from swarmmap.explore import CommunicationConfig, ExplorationConfig, explore
    from swarmmap.explore.occupancy import OccupancyConfig
    from swarmmap.explore.lidar import LidarConfig
    from swarmmap.maps.topology import occupancy_persistence

    cases = [(r.domain, r.betti1, "random") for r in
             (random_domain(np.random.default_rng([seed, k, 7]), width_m=(0.21, 0.45)) for k in range(n))]
    cases += [(dm.builtin(name), dm.builtin(name).topology().betti1, "thesis")
              for name in ("one-obstacle", "two-obstacles", "three-obstacles", "four-obstacles")]
    rows = []
    for k, (d, b1, kind) in enumerate(cases):
        for model in ("thesis", "log-odds"):
            r = explore(d, exploration=ExplorationConfig(robots=6, duration_s=90.0, speed_mps=0.3, levy_max_m=3.0),
                        lidar=LidarConfig(beams=36, range_max_m=0.6), occupancy=OccupancyConfig(model=model),
                        communication=CommunicationConfig(broadcast_range_m=1.0), rng=np.random.default_rng([seed, k]))
            p, obs = r.maps[0].occupancy()
            pers = occupancy_persistence(p, obs)
            row = {"kind": kind, "model": model}
            for rule in COUNT_RULES:
                c = count_features(pers, rule=rule)
                row[rule] = c.betti0 == 1 and c.betti1 == b1
            truth = d.rasterize(r.maps[0].grid)
            thr = count_features(pers).delta_opt
            row["wrong_rule"] = float(np.mean((p[obs] >= thr) != truth[obs]))
            row["wrong_fixed"] = float(r.misclassified[-1, 0])
            rows.append(row)
    return rows


def scale() -> list[dict]:
    """The thesis's 20 m cases: Fig. 5.9's failure case (300 robots, 200 s, Type II, 0.02 m cells,
    seeds 1-2) and Fig. 6.8 (200 robots, 1200 s, RSSI; the default score, which is relative to each
    sample's peak where sigma exceeds a cell) on the default 0.02 m cells for seeds 1-3, and on 0.2,
    0.1 and 0.05 m cells for seed 1: (b0, b1) per rule, the topology of the free space the robots
    truly visited (:func:`swarmmap.maps.truth.visited_topology`), the score used and the metric map's
    error."""
    d = dm.builtin("complex-20m")
    rows = []
    for label, model, robots, duration, start, runs in (
            ("Fig. 5.9", "odometry", 300, 200.0, "boundary", {1: (0.02,), 2: (0.02,)}),
            ("Fig. 6.8", "rssi", 200, 1200.0, "boundary", {1: (0.2, 0.1, 0.05, 0.02), 2: (0.02,), 3: (0.02,)})):
        for seed, cells in runs.items():
            swarm = SwarmConfig(robots=robots, duration_s=duration, start=start)
            sim = simulate(d, swarm, LocalizationConfig(model=model), rng=seed)
            for cell in cells:
                grid = GridGeometry.covering(d.origin_m, d.size_m, cell)
                truth = d.rasterize(grid)
                t0 = time.perf_counter()
                maps = make_maps(sim.log, grid, MappingConfig(resolution_m=cell, methods=("metric",)),
                                 localization_model=model, truth=truth)
                counts = {rule: (c.betti0, c.betti1) for rule in COUNT_RULES
                          for c in [count_features(maps.persistence, rule=rule)]}
                seen = visited_topology(sim.log, truth, grid, step_m=swarm.speed_mps * swarm.record_every_s)
                rows.append({"case": label, "seed": seed, "cells_m": cell, **counts, "mae": maps.metric["mae"],
                             "visited": (seen.betti0, seen.betti1), "score": maps.score,
                             "map_s": time.perf_counter() - t0})
    return rows


OPEN_MODELS = ("odometry", "odometry+boundary-fix", "exact")
BED_COLUMNS = (*COUNT_RULES, "visited")
"""The bed table's shares: one per rule, then the runs whose visited free space has the true topology."""


def open_square(side_m: float = 15.0, robots: int = 2500, duration_s: float = 600.0, cell_m: float = 0.05,
                seed: int = 1, models=OPEN_MODELS) -> list[dict]:
    """A large empty square nobody tuned for: the thesis's density (50 robots in 4 m^2), started
    uniformly, under each odometry model and exact localization, mapped with eq. 5.2's ``sum`` and
    with ``visits``: the counts (truth b0 = 1, b1 = 0), the metric error and the mean sigma near the
    walls and away from them (Type I's fixes make it vary across the domain)."""
    d = dm.from_shapes((side_m, side_m))
    grid = GridGeometry.covering(d.origin_m, d.size_m, cell_m)
    truth = d.rasterize(grid)
    rows = []
    for model in models:
        sim = simulate(d, SwarmConfig(robots=robots, duration_s=duration_s, start="uniform"),
                       LocalizationConfig(model=model), rng=seed)
        log = sim.log
        sigma = np.sqrt(0.5 * (log["cxx"] + log["cyy"]))
        wall = np.minimum.reduce([log["true_x"], side_m - log["true_x"], log["true_y"], side_m - log["true_y"]]) < 0.5
        for score in ("sum", "visits"):
            t0 = time.perf_counter()
            maps = make_maps(log, grid, MappingConfig(resolution_m=cell_m, score=score, methods=("metric",)),
                             localization_model=model, truth=truth)
            rows.append({"side_m": side_m, "robots": robots, "duration_s": duration_s, "model": model, "cells_m": cell_m,
                         "score": score, "b0": maps.count.betti0, "b1": maps.count.betti1, "mae": maps.metric["mae"],
                         "sigma_wall_m": float(sigma[wall].mean()), "sigma_middle_m": float(sigma[~wall].mean()),
                         "map_s": time.perf_counter() - t0})
    return rows


def _share(rows, rule):
    return f"{sum(r[rule] for r in rows)}/{len(rows)}" if rows else "-"


def main(argv=None):
    from rich.console import Console
    from rich.table import Table

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=100, help="random domains for Type II (a third as many for the others)")
    ap.add_argument("--seed", type=int, default=2026, help="the bed's seed")
    ap.add_argument("--detection", metavar="PNG", help="only: the detection limit table, and its figure to PNG")
    ap.add_argument("--rips", action="store_true", help="only: the chapter-4 point-cloud constructions "
                    "(studies/rips_constructions.py)")
    ap.add_argument("--scale", action="store_true", help="only: the thesis's 20 m cases (Figs. 5.9 and 6.8)")
    ap.add_argument("--cubical", action="store_true", help="only: the rules on explored occupancy maps (chapter 7)")
    ap.add_argument("--open", action="store_true", help="only: a large empty square under each localization model")
    ap.add_argument("--side", type=float, default=15.0, help="--open: the square's side, m")
    ap.add_argument("--robots", type=int, default=2500, help="--open: robots")
    ap.add_argument("--models", nargs="+", default=OPEN_MODELS, choices=OPEN_MODELS, help="--open: localization models")
    ap.add_argument("--score", default="auto", help="[mapping] score of the beds (default auto)")
    args = ap.parse_args(argv)
    if args.open:
        for r in open_square(args.side, args.robots, models=args.models):
            print(f"empty {r['side_m']:g} m square, {r['robots']} robots, {r['duration_s']:g} s, {r['model']}, "
                  f"{r['cells_m']:g} m cells, score {r['score']}: b0={r['b0']} b1={r['b1']} (truth 1 and 0), metric "
                  f"error {r['mae']:.3f}; sigma {r['sigma_wall_m']:.3f} m within 0.5 m of a wall, "
                  f"{r['sigma_middle_m']:.3f} m elsewhere; mapping {r['map_s']:.0f} s")
        return
    if args.scale:
        for r in scale():
            print(f"{r['case']} seed {r['seed']}, {r['cells_m']:g} m cells: " + ", ".join(
                f"{rule} b0={r[rule][0]} b1={r[rule][1]}" for rule in COUNT_RULES)
                + f"; metric error {r['mae']:.3f}; score {r['score']}; mapping {r['map_s']:.0f} s (truth: b0=1 b1=6; "
                f"the free space the robots visited: b0={r['visited'][0]} b1={r['visited'][1]})")
        return
    if args.cubical:
        t0 = time.perf_counter()
        rows = cubical()
        t = Table(title="chapter-7 cubical V-construction (6 lidar robots, 90 s): runs counted right")
        for col in ("domains", "model", *COUNT_RULES, "misclassified at the rule's threshold", "at the fixed one"):
            t.add_column(col, justify="right")
        for kind in ("random", "thesis"):
            for model in ("thesis", "log-odds"):
                sub = [r for r in rows if r["kind"] == kind and r["model"] == model]
                t.add_row(kind, model, *[_share(sub, rule) for rule in COUNT_RULES],
                          f"{np.mean([r['wrong_rule'] for r in sub]):.3f}", f"{np.mean([r['wrong_fixed'] for r in sub]):.3f}")
        Console(width=150).print(t)
        print(f"{len(rows)} runs in {time.perf_counter() - t0:.0f} s")
        return
    if args.rips:
        import rips_constructions

        rips_constructions.main([])
        return
    if args.detection:
        from swarmmap.io.atomic import write_png
        from figures import detection_figure

        t0 = time.perf_counter()
        rows = detection()
        t = Table(title="detection limit: seeds (of 5) whose barcode counts one central square (noise rule; in "
                  "brackets the point-cloud barcode of --method rips)")
        for col in ("localization", "cells (m)", "robots", "duration (s)", "final sigma (m)",
                    *[f"{w:g} m" for w in THICKNESS_M]):
            t.add_column(col, justify="right")
        for model in DETECTION:
            for robots, duration in BUDGETS:
                sub = [r for r in rows if r["model"] == model and r["robots"] == robots and r["duration_s"] == duration]
                t.add_row(model, f"{sub[0]['resolution_m']:g}", str(robots), f"{duration:g}",
                          f"{np.mean([r['sigma_m'] for r in sub]):.3f}",
                          *[f"{r['counted']}/{r['runs']} ({r['cloud_counted']})" for r in sub])
        Console(width=150).print(t)
        write_png(args.detection, detection_figure(rows))
        print(f"{len(rows) * 5} runs in {time.perf_counter() - t0:.0f} s; figure: {args.detection}")
        return
    console = Console(width=150)
    t = Table(title="counting rules: runs counted right (b0 = 1 and b1 = the true obstacles)")
    t.add_column("bed", justify="left")
    t.add_column("runs", justify="right")
    t.add_column("final sigma (m)", justify="right")
    for rule in COUNT_RULES:
        t.add_column(rule + (" (default)" if rule == MappingConfig().count_rule else ""), justify="right")
    t.add_column("visited = truth", justify="right")  # the data held the truth (visited_topology)
    t0 = time.perf_counter()
    for model, resolution, share, width in BEDS:
        n = max(1, round(args.runs * share))
        rows = bed(n, model, seed=args.seed, resolution_m=resolution, width_m=width, score=args.score)
        sigma = float(np.mean([r["sigma_m"] for r in rows]))
        t.add_row(f"random {width[0]:g}-{width[1]:g} m, {model}, {resolution:g} m cells", str(n), f"{sigma:.3f}",
                  *[_share(rows, rule) for rule in BED_COLUMNS])
        for lo, hi in ((0, 4), (4, 5), (5, 6), (6, 8), (8, 1000)):
            sub = [r for r in rows if lo <= r["thinnest_m"] / r["sigma_m"] < hi]
            label = f"  thinnest obstacle {lo}-{hi} sigma" if hi < 1000 else f"  thinnest obstacle >= {lo} sigma"
            if sub:
                t.add_row(label, str(len(sub)), "", *[_share(sub, rule) for rule in BED_COLUMNS])
        wide = [r for r in rows if r["thinnest_m"] >= 4 * r["sigma_m"]]
        t.add_row("  every obstacle >= 4 sigma", str(len(wide)), "", *[_share(wide, rule) for rule in BED_COLUMNS])
    bed_s = time.perf_counter() - t0
    rows = thesis(score=args.score)
    t.add_row("thesis's four domains, odometry", str(len(rows)), f"{np.mean([r['sigma_m'] for r in rows]):.3f}",
              *[_share(rows, rule) for rule in BED_COLUMNS])
    for name in ("one-obstacle", "two-obstacles", "three-obstacles", "four-obstacles"):
        sub = [r for r in rows if r["domain"] == name]
        t.add_row(f"  {name}", str(len(sub)), "", *[_share(sub, rule) for rule in BED_COLUMNS])
    console.print(t)
    print(f"the random beds took {bed_s:.0f} s ({sum(max(1, round(args.runs * b[2])) for b in BEDS)} runs, one core)")


if __name__ == "__main__":
    main()
