"""Routes a robot can drive: true clearances of planned routes, and queries per second.

1. On maps the robots made (the thesis's section-5.7 settings: 50 robots, 160 s, Type II odometry)
   of the thesis's four domains and of random domains (:mod:`swarmmap.domains.testbed`), random queries
   whose start and goal keep the clearance C (twice the final sigma) from every *true* obstacle
   and wall are planned on the estimated map in both modes. Each route's true clearance is
   measured on a 5 mm raster of the true domain (exact distance transform). Printed: queries
   planned and refused, routes that cross a true obstacle, routes closer to one than C minus the
   map's boundary error (how far a true obstacle reaches past the estimated ones), and the
   distribution of true clearance minus C.
2. Queries per second on the roadmap of a 1000 x 1000 map, after the planner is built, against
   the reference of a Dijkstra search over every free cell of the grid.
"""
from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.sparse import csgraph

from swarmmap import domains as dm
from swarmmap.maps import roadmap, segment
from swarmmap.errors import SwarmmapError
from swarmmap.grid import GridGeometry
from swarmmap.maps.stage import MappingConfig, make_maps
from swarmmap.maps.plan import RoutePlanner
from swarmmap.sim import LocalizationConfig, SwarmConfig, simulate
from swarmmap.domains.testbed import random_domain
from swarmmap.maps.truth import boundary_error, true_clearance


def queries(domains, *, n_queries: int, seed: int = 7) -> dict:
    rng = np.random.default_rng(seed)
    out = {"planned": 0, "queries_planned": 0, "refused": 0, "refused_end": 0, "crossed": 0, "closer": 0, "margins": [], "errors": [],
           "safest_lower": 0}
    for k, domain in enumerate(domains):
        sim = simulate(domain, SwarmConfig(), LocalizationConfig(), rng=np.random.default_rng([seed, k]))
        grid = GridGeometry.covering(domain.origin_m, domain.size_m, 0.02)
        maps = make_maps(sim.log, grid, MappingConfig(methods=("topological",)))
        planner = RoutePlanner.build(maps.agvd.clearance_m, maps.agvd.cells, grid)
        last = sim.log["t"] == sim.log["t"].max()
        c = 2.0 * float(np.sqrt(0.5 * (sim.log["cxx"][last] + sim.log["cyy"][last])).mean())
        fine, true = true_clearance(domain)
        err = boundary_error(maps.occupied, grid, domain)
        out["errors"].append(err)
        done = 0
        while done < n_queries:
            s, t = rng.uniform(0.0, domain.size_m[0], (2, 2))
            iy, ix = fine.to_index(np.array([s, t]))
            if true[iy, ix].min() < c:
                continue
            done += 1
            routes = []
            for mode in ("shortest", "safest"):
                try:
                    routes.append(planner.plan(s, t, clearance_m=c, mode=mode))
                except SwarmmapError as exc:
                    out["refused"] += 1
                    out["refused_end"] += "expected a point at least the clearance" in str(exc)
            for r in routes:
                out["planned"] += 1
                dense = np.concatenate([a + np.linspace(0, 1, 200)[:, None] * (b - a)
                                        for a, b in zip(r.points[:-1], r.points[1:])])
                fy, fx = fine.to_index(dense)
                got = float(true[fy, fx].min())
                out["crossed"] += got < 0
                out["closer"] += got < c - err
                out["margins"].append(got - c)
            out["queries_planned"] += bool(routes)
            if len(routes) == 2:
                out["safest_lower"] += routes[1].min_clearance_m < routes[0].min_clearance_m - 1e-12
    return out


def speed(n: int = 1000, n_queries: int = 200) -> dict:
    """Queries per second on a 1000 x 1000 map's roadmap, and a grid Dijkstra per query for reference."""
    rng = np.random.default_rng(0)
    d = dm.builtin("four-obstacles")
    grid = GridGeometry.covering((0, 0), (2, 2), 2.0 / n)
    occ = d.rasterize(grid)
    seg = segment.segment_obstacles(np.where(occ, 0.0, 1.0), 0.5)
    vd = roadmap.agvd(~occ, seg.labels, grid)
    t0 = time.perf_counter()
    planner = RoutePlanner.build(vd.clearance_m, vd.cells, grid)
    build_s = time.perf_counter() - t0
    pts = rng.uniform(0.05, 1.95, (4 * n_queries, 2))
    pts = pts[planner.clearance_at(pts) >= 0.05][: 2 * n_queries].reshape(-1, 2, 2)
    t0 = time.perf_counter()
    for s, t in pts:
        planner.plan(s, t, clearance_m=0.05)
    per_s = len(pts) / (time.perf_counter() - t0)
    # reference: Dijkstra over every free cell (8-neighbours) from one start
    free = np.flatnonzero(~occ.ravel())
    idx = -np.ones(occ.size, np.int64)
    idx[free] = np.arange(free.size)
    rows, cols = [], []
    for off in (1, n, n + 1, n - 1):
        a = free[(free + off < occ.size)]
        b = a + off
        ok = idx[b] >= 0
        rows.append(idx[a[ok]])
        cols.append(idx[b[ok]])
    import scipy.sparse as sp

    r, c = np.concatenate(rows), np.concatenate(cols)
    g = sp.coo_matrix((np.ones(r.size), (r, c)), shape=(free.size, free.size)).tocsr()
    t0 = time.perf_counter()
    csgraph.dijkstra(g, directed=False, indices=0, limit=np.inf)
    ref_s = time.perf_counter() - t0
    return {"cells": n * n, "agvd_cells": len(planner.cells), "build_s": build_s, "queries_per_s": per_s,
            "grid_dijkstra_s": ref_s}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-map", type=int, default=90, help="queries per map (16 maps; each planned in both modes)")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    domains = [dm.builtin(n) for n in ("one-obstacle", "two-obstacles", "three-obstacles", "four-obstacles")] * 2
    domains += [random_domain(np.random.default_rng([11, k])).domain for k in range(8)]
    q = queries(domains, n_queries=args.per_map)
    m = np.array(q["margins"])
    print(f"routes on 16 estimated maps ({len(domains) * args.per_map} queries x 2 modes, C = twice the final sigma): "
          f"{q['queries_planned']} queries got routes, {q['planned']} routes planned, {q['refused']} refused ({q['refused_end']} because start or goal is nearer than C to an "
          f"estimated obstacle, the others because no route keeps C); {q['crossed']} cross a true obstacle; {q['closer']} come "
          f"closer to one than C minus the map's boundary error (that error: median {np.median(q['errors']):.3f} m, "
          f"max {np.max(q['errors']):.3f} m); safest below shortest's clearance: {q['safest_lower']}")
    print("true clearance minus C (m): min {:.3f}, 1 % {:.3f}, 5 % {:.3f}, median {:.3f}, 95 % {:.3f}".format(
        m.min(), *np.percentile(m, [1, 5, 50, 95])))
    s = speed()
    print(f"1000 x 1000 map: planner built in {s['build_s']:.2f} s over {s['agvd_cells']} AGVD cells; "
          f"{s['queries_per_s']:.0f} queries/s (goal >= 100/s); one Dijkstra over every free cell takes "
          f"{s['grid_dijkstra_s']:.2f} s ({1 / s['grid_dijkstra_s']:.1f}/s); {time.perf_counter() - t0:.0f} s in all")


if __name__ == "__main__":
    main()
