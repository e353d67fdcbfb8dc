"""Chapter 4's point-cloud constructions side by side, on domains nobody tuned for and the thesis's four.

Every case is one run at the thesis's chapter-4 settings (30 robots, 200 s, Type II odometry,
0.02 m cells): its p_f map (as ``swarmmap run`` makes it), then each construction's barcode of
a point cloud drawn from it, counted by every rule of
:func:`swarmmap.maps.topology.count_features`:

* ``thesis``: Algorithm 1 (16,000 uniform samples kept where p_f >= 0.2), 1,000 max-min landmarks,
  a Rips filtration up to 3 Delta (section 4.5).
* ``alpha-dense``: the same rejection on 4x the samples, an alpha complex on the whole cloud, to
  3 Delta of the thesis's landmarks.
* ``dtm``: a cloud drawn with acceptance p_f (denser where the map is surer of free space), the
  DTM-weighted Rips filtration (Anai et al., GUDHI's ``DTMRipsComplex``) on max-min landmarks with the
  distance-to-measure from the whole cloud.
* ``alpha-opt``: the thesis's construction with Algorithm 1's threshold chosen from the data
  instead of a fixed 0.2: the free/obstacle threshold alpha_opt that the map's own grid barcode
  sets (section 5.4.1), counted by its arrows; ``swarmmap run --method rips``'s default.
* ``p_f``: the cloud keeps p_f as weights: uniform samples, max-min landmarks (one per 3 cells),
  each the value f = 1 - p_f of its cell, their Delaunay triangulation (a triangulation of the
  domain) filtered by f (lower-star: a simplex enters with its last vertex) over the grid path's
  range [0.1, 0.9].

The distance-based constructions are counted with the grid's least persistence (0.35 of a 0.8-wide
range) scaled to their range, as ``counting.py --rips`` has it. ``--tune`` runs the tuning bed
(its own seeds); the bed reported in the docs is the other one.
"""
from __future__ import annotations

import argparse
import multiprocessing
import time

import numpy as np

from swarmmap import domains as dm
from swarmmap.domains.testbed import random_domain
from swarmmap.grid import GridGeometry
from swarmmap.maps import cloud, topology
from swarmmap.maps.stage import MappingConfig, make_maps
from swarmmap.maps.cloud import CLOSE_MARGIN
from swarmmap.maps.topology import COUNT_RULES, Persistence, count_features
from swarmmap.sim import LocalizationConfig, SwarmConfig, simulate

CONSTRUCTIONS = ("thesis", "alpha-dense", "dtm", "alpha-opt", "p_f")
DEFAULT_RULE = {"thesis": "arrows", "alpha-opt": "arrows"}
"""Each construction's rule in ``swarmmap run`` where it is not the noise rule: the thesis's arrows."""
SIZES_M = ((0.21, 0.26), (0.26, 0.31), (0.31, 0.38), (0.38, 0.46))


def p_free_of(domain, seed) -> tuple[np.ndarray, GridGeometry]:
    """One chapter-4 run's p_f map (0.02 m cells), as ``swarmmap run`` makes it."""
    log = simulate(domain, SwarmConfig(robots=30, duration_s=200.0), LocalizationConfig(),
                   rng=np.random.default_rng(seed)).log
    grid = GridGeometry.covering(domain.origin_m, domain.size_m, 0.02)
    maps = make_maps(log, grid, MappingConfig(resolution_m=0.02, methods=()), localization_model="odometry")
    return maps.evidence.p_free, grid


def construct(name: str, p_free: np.ndarray, grid: GridGeometry, rng: np.random.Generator) -> Persistence:
    import gudhi

    if name == "thesis":
        return cloud.rips_persistence(p_free, grid, rng=rng)[0]
    if name == "alpha-dense":
        pc = cloud.point_cloud(p_free, grid, samples=64_000, threshold=0.2, rng=rng)
        _, delta = cloud.maxmin_landmarks(pc, 1000, rng=rng)
        top = 3.0 * delta
        st = gudhi.AlphaComplex(points=pc).create_simplex_tree(max_alpha_square=(top / 2) ** 2)
        return Persistence(cloud.distance_pairs(st, (top / 2) ** 2, alpha=True), (0.0, top))
    if name == "dtm":
        from gudhi.point_cloud.dtm import DistanceToMeasure
        from gudhi.weighted_rips_complex import WeightedRipsComplex
        from scipy.spatial.distance import cdist

        xmin, xmax, ymin, ymax = grid.bounds_m
        pts = np.column_stack([rng.uniform(xmin, xmax, 16_000), rng.uniform(ymin, ymax, 16_000)])
        iy, ix = grid.to_index(pts)
        pc = pts[rng.random(len(pts)) < p_free[iy, ix]]
        marks, delta = cloud.maxmin_landmarks(pc, 1000, rng=rng)
        k = 50
        dtm = DistanceToMeasure(k, q=2).fit(pc).transform(marks)
        top = 3.0 * delta + 2.0 * float(np.median(dtm))
        st = WeightedRipsComplex(distance_matrix=cdist(marks, marks), weights=dtm,
                                 max_filtration=top).create_simplex_tree(max_dimension=2)
        return Persistence(cloud.distance_pairs(st, top), (0.0, top))
    if name == "alpha-opt":  # Algorithm 1 at the threshold the map's own grid barcode sets (its alpha_opt)
        alpha = count_features(topology.grid_persistence(p_free)).alpha_opt
        return cloud.rips_persistence(p_free, grid, threshold=alpha, rng=rng)[0]
    if name == "p_f":
        return cloud.weighted_persistence(p_free, grid, landmarks=cloud.landmark_count(None, grid), rng=rng)[0]
    raise ValueError(name)


def count(name: str, pers: Persistence, rule: str):
    if name == "p_f":
        return count_features(pers, rule=rule)
    return count_features(pers, rule=rule, min_persistence=0.35 / 0.8 * pers.range_[1])


def cases(n: int, seed: int, *, thesis: bool = True) -> list:
    """``n`` random domains (obstacles 0.21-0.45 m thick) and, with ``thesis``, the thesis's four x 10
    seeds: (domain, true b1, kind, thinnest obstacle m)."""
    out = [(r.domain, r.betti1, "random", min(r.widths_m))
           for r in (random_domain(np.random.default_rng([seed, k, 38]), width_m=(0.21, 0.45)) for k in range(n))]
    for name in ("one-obstacle", "two-obstacles", "three-obstacles", "four-obstacles") if thesis else ():
        d = dm.builtin(name)
        out += [(d, d.topology().betti1, "thesis", np.nan)] * 10
    return out


def one_case(job) -> dict:
    """One case's run and every construction's counts: {kind, betti1, thinnest_m, NAME:s (seconds),
    NAME:RULE (b0 and b1 right), NAME:RULE:b1, NAME:RULE:margin (a share of the range)}."""
    k, (d, b1, kind, thinnest), seed, names = job
    p, grid = p_free_of(d, [seed, k])
    row = {"kind": kind, "betti1": b1, "thinnest_m": thinnest}
    for name in names:
        t = time.perf_counter()
        pers = construct(name, p, grid, np.random.default_rng([seed, k, 1]))
        row[name + ":s"] = time.perf_counter() - t
        for rule in COUNT_RULES:
            c = count(name, pers, rule)
            row[f"{name}:{rule}"] = c.betti0 == 1 and c.betti1 == b1
            row[f"{name}:{rule}:b1"] = c.betti1 == b1
            row[f"{name}:{rule}:margin"] = c.margin / (pers.range_[1] - pers.range_[0])
    return row


def main(argv=None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=100, help="random domains")
    ap.add_argument("--seed", type=int, default=2027, help="the bed's seed (the tuning bed: 4038)")
    ap.add_argument("--tune", action="store_true", help="the tuning bed: seed 4038, random domains only")
    ap.add_argument("--only", nargs="*", default=CONSTRUCTIONS)
    ap.add_argument("--workers", type=int, default=2, help="processes, one case each at a time")
    args = ap.parse_args(argv)
    seed = 4038 if args.tune else args.seed
    t0 = time.perf_counter()
    jobs = [(k, case, seed, tuple(args.only)) for k, case in enumerate(cases(args.runs, seed, thesis=not args.tune))]
    with multiprocessing.get_context("spawn").Pool(args.workers) as pool:
        rows = pool.map(one_case, jobs, chunksize=1)
    print(f"{len(rows)} runs ({args.runs} random domains, seed {seed}{'' if args.tune else ', and the thesis four x 10 seeds'}) "
          f"in {time.perf_counter() - t0:.0f} s on {args.workers} processes; runs counted right (b0 = 1 and b1 the "
          "truth's), per construction and rule:")
    for name in args.only:
        parts = []
        for kind in ("random", "thesis"):
            sub = [r for r in rows if r["kind"] == kind]
            if not sub:
                continue
            parts.append(kind + " " + ", ".join(f"{rule} {sum(r[f'{name}:{rule}'] for r in sub)}/{len(sub)}"
                                                for rule in COUNT_RULES))
        secs = np.mean([r[name + ':s'] for r in rows])
        print(f"  {name} ({secs:.2f} s a barcode): " + "; ".join(parts))
    rnd = [r for r in rows if r["kind"] == "random"]
    print("random domains by their thinnest obstacle, each construction at its rule in swarmmap run (arrows for "
          "thesis and alpha-opt, noise for the others), runs counted right:")
    for name in args.only:
        rule = DEFAULT_RULE.get(name, "noise")
        cells = []
        for lo, hi in SIZES_M:
            sub = [r for r in rnd if lo <= r["thinnest_m"] < hi]
            cells.append(f"{lo:g}-{hi:g} m {sum(r[f'{name}:{rule}'] for r in sub)}/{len(sub)}")
        b1 = sum(r[f"{name}:{rule}:b1"] for r in rnd)
        print(f"  {name} ({rule}): " + ", ".join(cells) + f"; b1 alone right {b1}/{len(rnd)}")
    for name in args.only:
        rule = DEFAULT_RULE.get(name, "noise")
        right = np.array([r[f"{name}:{rule}"] for r in rows])
        margin = np.array([r[f"{name}:{rule}:margin"] for r in rows])
        close = margin < CLOSE_MARGIN
        print(f"  {name} ({rule}): margins under {CLOSE_MARGIN:g} of the range (warned as close calls) in "
              f"{close.sum()} of {len(rows)} runs, {int((close & ~right).sum())} of the {int((~right).sum())} "
              f"miscounted; median margin {np.median(margin):.2f} of the range")
    return rows


if __name__ == "__main__":
    main()
