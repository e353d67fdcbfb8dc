"""Laser-log maps against an independent hit/miss grid, and chapter 7's maps against the truth.

The reference is written here, not with the product's code: every beam sampled every quarter cell
(not traversed exactly), each beam counted on its own (no once-per-scan rule): a cell's hits are
the beams that end in it, its misses the beams that pass it; occupied where hits / (hits + misses)
>= 0.25 and at least one hit; hits cut at and no-returns passing up to the same usable range, each
no-return bounded as the map's rule says (``no_returns``: by the nearest hits on either side of it,
found by walking the scan). For every CARMEN log in ``../shared/data/carmen_logs`` (today the
Intel Research Lab's), with ``swarmmap map occupancy``'s defaults, each model and each no-return
rule: recall (the reference's occupied cells with one of ours within 0.1 m) and precision (ours
with one of the reference's within 0.1 m), the unknown share, the free cells outside the building
(the region the hits alone observe, closed and filled) and whether any free cell lies beyond the
usable range of every scan, and how many cells that at least three hits end in the map calls free
(obstacles the no-returns erased, beside those moving people leave). For chapter 7, the explore
built-ins' final misclassified share and coverage under each occupancy model (the same code
updates both).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from scipy import ndimage

DURATION_S = 120.0
"""explore_rows: each built-in exploration cut to this many seconds."""
DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "carmen_logs"


def _reach(ranges, hit, usable_m: float, rule: str) -> list[float]:
    """Each beam's no-return reach, m, walking out from it to the nearest hit on either side."""
    out = []
    for i in range(len(ranges)):
        bound = usable_m if rule != "ignore" else 0.0
        if rule == "bounded":
            for step in (-1, 1):
                j = i + step
                while 0 <= j < len(ranges) and not hit[j]:
                    j += step
                if 0 <= j < len(ranges):
                    bound = min(bound, ranges[j])
        out.append(bound)
    return out


def reference_counts(scans, grid, usable_m: float, *, cap_m: float | None = None, rule: str = "bounded"):
    """(hits, misses) per cell of ``grid``, by sampling each beam every quarter cell; hits at or
    beyond ``cap_m`` (or the scan's range_max) are no-returns, which clear as ``rule`` says
    (``LaserConfig.no_returns``)."""
    (gx, gy), (dx, dy), (ny, nx) = grid.origin_m, grid.cell_m, grid.shape
    hits, misses = np.zeros((ny, nx), int), np.zeros((ny, nx), int)
    for k in range(len(scans)):
        x0, y0 = scans["x"][k], scans["y"][k]
        top = float(scans["range_max"][k]) if cap_m is None else min(float(scans["range_max"][k]), cap_m)
        valid = [(rb, ab) for rb, ab in zip(scans.ranges[k], scans["theta"][k] + scans.angles(k))
                 if rb > 0 and not np.isnan(rb)]
        is_hit = [rb < top for rb, _ in valid]
        reach = _reach([rb for rb, _ in valid], is_hit, usable_m, rule)
        for (rb, ab), hit, length in zip(valid, is_hit, reach):
            length = rb if hit else length
            s = np.arange(0.0, length, dx / 4)
            ix = np.floor((x0 + s * np.cos(ab) - gx) / dx).astype(int)
            iy = np.floor((y0 + s * np.sin(ab) - gy) / dy).astype(int)
            ok = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
            cells = np.unique(iy[ok] * nx + ix[ok])
            end = None
            if hit:
                ex, ey = int(np.floor((x0 + rb * np.cos(ab) - gx) / dx)), int(np.floor((y0 + rb * np.sin(ab) - gy) / dy))
                if 0 <= ex < nx and 0 <= ey < ny:
                    end = ey * nx + ex
                    hits.flat[end] += 1
            cells = cells[cells != end] if end is not None else cells
            misses.flat[cells] += 1
    return hits, misses


def reference_occupied(scans, grid, usable_m: float, *, cap_m: float | None = None, rule: str = "bounded",
                       threshold: float = 0.25) -> np.ndarray:
    hits, misses = reference_counts(scans, grid, usable_m, cap_m=cap_m, rule=rule)
    return (hits > 0) & (hits >= threshold * (hits + misses))


def building(scans, grid, usable_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(the building: the cells the hits within the usable range pass or end in, no-returns left
    out, closed over 0.9 m and with their holes filled; the cells at least three of those hits end
    in, obstacles no no-return should erase)."""
    hits, misses = reference_counts(scans, grid, usable_m, cap_m=usable_m, rule="ignore")
    closed = ndimage.binary_closing(hits + misses > 0, structure=np.ones((9, 9), bool), iterations=2)
    return ndimage.binary_fill_holes(closed), hits >= 3


def recall_precision(ours: np.ndarray, ref: np.ndarray, *, tolerance_cells: int = 1) -> tuple[float, float]:
    """Recall: the reference's occupied cells with one of ours within ``tolerance_cells``
    (Chebyshev); precision: ours with one of the reference's within it."""
    k = np.ones((2 * tolerance_cells + 1,) * 2, bool)
    near_ours = ndimage.binary_dilation(ours, structure=k)
    near_ref = ndimage.binary_dilation(ref, structure=k)
    recall = float((ref & near_ours).sum() / max(ref.sum(), 1))
    precision = float((ours & near_ref).sum() / max(ours.sum(), 1))
    return recall, precision


def beyond_usable(scans, grid, free: np.ndarray, usable_m: float) -> int:
    """Free cells farther than the usable range from every scan pose (plus a cell)."""
    d = np.full(grid.shape, np.inf)
    c = grid.centres()
    for x, y in zip(scans["x"], scans["y"]):
        d = np.minimum(d, np.hypot(c[..., 0] - x, c[..., 1] - y))
    return int((free & (d > usable_m + max(grid.cell_m))).sum())


RULES = (("counting", "bounded"), ("counting", "usable"), ("counting", "ignore"), ("log-odds", "bounded"),
         ("thesis", "bounded"))
"""log_rows: (model, no_returns) mapped; the default first."""


def log_rows(rules=RULES) -> list[dict]:
    from swarmmap.io.logs import read_carmen
    from swarmmap.maps.laser import LaserConfig, map_scans

    rows = []
    for path in sorted(DATA.glob("*.log*")) if DATA.is_dir() else []:
        scans = read_carmen(path).scans
        inside = {}  # the building on each grid (a rule that clears farther spans a larger box)
        for model, rule in rules:
            cfg = LaserConfig(model=model, no_returns=rule)
            m = map_scans(scans, config=cfg)
            if m.grid.shape not in inside:
                inside[m.grid.shape] = building(scans, m.grid, m.usable_range_m)
            ref = reference_occupied(scans, m.grid, m.usable_range_m, cap_m=m.range_cap_m, rule=rule)
            occupied, counts = m.census(cfg.fixed_threshold)
            free = m.observed & ~occupied
            rec, prec = recall_precision(occupied, ref)
            rows.append({"log": path.name, "model": model, "no_returns": rule, "recall": rec, "precision": prec,
                         "unknown": counts["unknown_cells"] / (counts["width"] * counts["height"]),
                         "usable_m": m.usable_range_m, "occupied": counts["occupied_cells"],
                         "reference_occupied": int(ref.sum()),
                         "free_outside": int((free & ~inside[m.grid.shape][0]).sum()),
                         "hit_cells_free": int((free & inside[m.grid.shape][1]).sum()),
                         "free_beyond_reach": beyond_usable(scans, m.grid, free, max(m.usable_range_m, m.range_cap_m))})
    return rows


def explore_rows(seeds=(1, 2), duration_s: float = DURATION_S) -> list[dict]:
    """Chapter 7's built-in explorations (cave, office, plain; reduced to 120 s) under each occupancy
    model: the final coverage and misclassified share of robot 0's map."""
    from dataclasses import replace

    from swarmmap.domains.sources import build_domain
    from swarmmap.explore import explore
    from swarmmap.scenario import load_any_scenario

    rows = []
    for name in ("explore-cave", "explore-office", "explore-plain"):
        sc = load_any_scenario(name)
        domain = build_domain(sc.domain)
        for model in ("thesis", "log-odds"):
            for seed in seeds:
                r = explore(domain, exploration=replace(sc.exploration, duration_s=min(sc.exploration.duration_s, duration_s)),
                            lidar=sc.lidar, occupancy=replace(sc.occupancy, model=model),
                            communication=sc.communication, rng=seed)
                rows.append({"scenario": name, "model": model, "seed": seed, "coverage": float(r.coverage[-1, 0]),
                             "misclassified": float(r.misclassified[-1, 0])})
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--no-explore", action="store_true")
    args = ap.parse_args(argv)
    logs = log_rows()
    if not logs:
        print("no CARMEN log in ../shared/data/carmen_logs: skipped")
    for r in logs:
        print(f"{r['log']}, {r['model']}, no-returns {r['no_returns']}: recall {r['recall']:.3f}, precision "
              f"{r['precision']:.3f} against the independent hit/miss grid (0.1 m; goal >= 0.9 both), {r['occupied']} "
              f"occupied cells (reference {r['reference_occupied']}), unknown {100 * r['unknown']:.0f} % of the box, "
              f"usable range {r['usable_m']:.2f} m, free cells outside the building: {r['free_outside']}, beyond "
              f"every scan's reach: {r['free_beyond_reach']}; cells 3+ hits end in but free: {r['hit_cells_free']}")
    if not args.no_explore:
        for r in explore_rows():
            print(f"{r['scenario']} ({r['model']}, seed {r['seed']}, 120 s): coverage {r['coverage']:.3f}, "
                  f"misclassified {r['misclassified']:.4f}")
    return logs


if __name__ == "__main__":
    sys.exit(0 if main() is not None else 1)
