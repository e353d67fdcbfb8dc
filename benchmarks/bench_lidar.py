"""Chapter 7's speed: rays, map updates, beam information, consensus exchanges, and 50 robots against the clock.

1. ``swarmmap.explore.lidar.cast_rays`` on one core against a plain NumPy ray march (every ray advanced
   by a quarter cell per step, all rays at once) on the same raster and rays; the ranges agree to
   the march's step.
2. Scans added to a map per second (``swarmmap.explore.occupancy.update``, one numba kernel per scan)
   against a per-beam Python loop over the same cells (the update before the kernel); the maps agree
   to the last bit of the logarithm.
3. The information of a beam (``swarmmap.explore.information``, eqs. 7.6-7.8) per second, in the numba kernel and in
   a NumPy reference of the same estimator (every pair of the mixture's components at once).
4. One consensus exchange between two maps of a 90 m x 80 m domain at 0.1 m cells that differ in a
   few tiles (the common case late in a run: neighbours have already agreed) with tile tracking,
   against averaging the two full grids.
5. 50 robots with lidar, MI headings and consensus on Freiburg (90 m x 80 m) for 3600 simulated
   seconds (``--freiburg-seconds``): the real-time factor (goal at least 20x on the 2-core machine).
"""
from __future__ import annotations

import time

import numpy as np

from swarmmap import domains as dm
from swarmmap.grid import GridGeometry
from swarmmap.explore.consensus import exchange
from swarmmap.explore.occupancy import OccupancyConfig, OccupancyMap, beam_cells, thesis_l, update
from swarmmap.explore.lidar import cast_rays, free_squares


def _numpy_march(occ, grid, poses, angles, s_max, step=None):
    step = 0.25 * min(grid.cell_m) if step is None else step
    x = np.repeat(poses[:, 0], len(angles))
    y = np.repeat(poses[:, 1], len(angles))
    a = (poses[:, 2][:, None] + angles[None, :]).ravel()
    ux, uy = np.cos(a), np.sin(a)
    out = np.full(x.size, s_max)
    alive = np.ones(x.size, bool)
    for t in np.arange(0.0, s_max, step):
        px, py = x + t * ux, y + t * uy
        iy, ix, inside = grid.to_index(np.column_stack([px, py]), outside="mask")
        hit = alive & (~inside | occ[iy, ix])
        out[hit] = t
        alive &= ~hit
        if not alive.any():
            break
    return out.reshape(len(poses), len(angles))


def rays(n_poses: int = 2000, beams: int = 360, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    grid = GridGeometry.covering((0, 0), (40.0, 30.0), 0.05)
    occ = np.ascontiguousarray(rng.random(grid.shape) < 0.02, dtype=np.uint8)
    poses = np.column_stack([rng.uniform(1, 39, n_poses), rng.uniform(1, 29, n_poses), rng.uniform(-3, 3, n_poses)])
    angles = np.linspace(-np.pi, np.pi, beams, endpoint=False)
    out = np.empty((n_poses, beams))
    args = (occ, free_squares(occ), 0.0, 0.0, 0.05, 0.05, poses, angles, 2.0, np.zeros((0, 2)), 0.0, out)
    cast_rays(*args)  # compile
    t0 = time.perf_counter()
    n = cast_rays(*args)
    fast = n / (time.perf_counter() - t0)
    plain = np.empty_like(out)
    t0 = time.perf_counter()
    cast_rays(occ, np.zeros((0, 0), np.uint8), *args[2:-1], plain)
    cell_by_cell = n / (time.perf_counter() - t0)
    assert np.allclose(plain, out, atol=1e-9)
    sub = slice(0, 200)
    t0 = time.perf_counter()
    ref = _numpy_march(occ.astype(bool), grid, poses[sub], angles, 2.0)
    slow = ref.size / (time.perf_counter() - t0)
    # agreement with a fine march (0.5 mm; the quarter-cell march steps over cells a ray only grazes)
    fine = _numpy_march(occ.astype(bool), grid, poses[:10], angles, 2.0, step=5e-4)
    differ = np.abs(fine - out[:10]) > 1e-3
    return {"rays_per_s": fast, "cell_by_cell_rays_per_s": cell_by_cell, "numpy_rays_per_s": slow, "differ": int(differ.sum()), "checked": differ.size}


def _python_update(m, pose, angles, ranges, *, range_max, sigma=0.0):
    """The reference: each beam's cells from ``beam_cells``, combined in a dict (the largest l), added
    cell by cell (the thesis's model)."""
    import math

    cfg, g = m.config, m.grid
    x, y, th = pose
    cap = int(2 * (range_max / min(g.cell_m) + 2)) + 4
    out = np.empty(cap, np.int64), np.empty(cap, np.int64), np.empty(cap)
    cells = {}
    for a, z in zip(angles, ranges):
        k = beam_cells(g.origin_m[0], g.origin_m[1], g.cell_m[0], g.cell_m[1], x, y, math.cos(th + a),
                       math.sin(th + a), min(z, range_max), *out)
        ok = (out[0][:k] >= 0) & (out[0][:k] < g.shape[0]) & (out[1][:k] >= 0) & (out[1][:k] < g.shape[1])
        vals = thesis_l(out[2][:k], z, range_max=range_max, sigma=sigma, p_free=cfg.p_free, p_far=cfg.p_far,
                        p_hit=cfg.p_hit)
        if k and z < range_max - sigma:
            vals[k - 1] = cfg.p_hit  # the cell that holds a hit's end
        for cy, cx, v in zip(out[0][:k][ok].tolist(), out[1][:k][ok].tolist(), vals[ok].tolist()):
            cells[(cy, cx)] = max(cells.get((cy, cx), 0.0), v)
    n = cfg.tile_cells
    for (cy, cx), v in cells.items():
        t = m.tile(cy // n, cx // n)
        t.values[cy % n, cx % n] += -math.log(v) if v > 0 else 50.0
        t.observed[cy % n, cx % n] = True
        t.touch()


def update_speed(scans: int = 300, seed: int = 0) -> dict:
    """Scans of 72 beams (ranges 0.3-2 m, a fifth no-returns) from random poses on a 40 m x 30 m map at
    0.05 m cells, added by ``update`` and by the Python reference."""
    rng = np.random.default_rng(seed)
    d = dm.from_shapes((40.0, 30.0))
    cfg = OccupancyConfig(resolution_m=0.05)
    angles = np.linspace(-np.pi, np.pi, 72, endpoint=False)
    poses = np.column_stack([rng.uniform(1, 39, scans), rng.uniform(1, 29, scans), rng.uniform(-3, 3, scans)])
    ranges = np.where(rng.random((scans, 72)) < 0.2, 2.0, rng.uniform(0.3, 2.0, (scans, 72)))
    fast, ref = OccupancyMap.over(d, cfg), OccupancyMap.over(d, cfg)
    update(OccupancyMap.over(d, cfg), poses[0], angles, ranges[0], range_max=2.0)  # compile
    t0 = time.perf_counter()
    for p, z in zip(poses, ranges):
        update(fast, p, angles, z, range_max=2.0, sigma=0.01)
    t_fast = time.perf_counter() - t0
    t0 = time.perf_counter()
    for p, z in zip(poses, ranges):
        _python_update(ref, p, angles, z, range_max=2.0, sigma=0.01)
    t_ref = time.perf_counter() - t0
    (a, obs_a), (b, obs_b) = fast.dense(), ref.dense()
    return {"scans_per_s": scans / t_fast, "reference_scans_per_s": scans / t_ref,
            "same_cells": bool(np.array_equal(obs_a, obs_b)), "max_diff": float(np.abs(a - b).max())}


def _numpy_information(p, d, s_max, sigma):
    free = np.concatenate([[1.0], np.cumprod(1.0 - p)])
    w = np.append(free[:-1] * p, free[-1])
    mu = np.append(np.clip(d, 0.0, s_max), s_max)
    k = np.exp(-((mu[:, None] - mu[None, :]) ** 2) / (8 * sigma ** 2)) @ w
    keep = w > 0
    return float(-np.sum(w[keep] * np.log2(k[keep])))


def information_speed(beams: int = 20000, seed: int = 0) -> dict:
    """Beams of 40 cells (0.05 m apart, P drawn from known-free, unknown and occupied values) through
    ``swarmmap.explore.information.beam_information``'s kernel and the NumPy reference."""
    from swarmmap.explore.information import _mixture_information, _weights, beam_information

    rng = np.random.default_rng(seed)
    p = rng.choice([1e-6, 0.02, 0.5, 0.5, 0.9], (beams, 40))
    d = 0.05 * (np.arange(40) + 0.5)
    w, mu = np.empty(41), np.empty(41)
    beam_information(p[0], d, range_max=2.0, sigma=0.01)  # compile
    t0 = time.perf_counter()
    fast = np.empty(beams)
    for i in range(beams):
        _weights(p[i], d, 2.0, w, mu)
        fast[i] = _mixture_information(w, mu, 0.01, False)
    t_fast = time.perf_counter() - t0
    n_ref = beams // 10
    t0 = time.perf_counter()
    ref = np.array([_numpy_information(p[i], d, 2.0, 0.01) for i in range(n_ref)])
    t_ref = time.perf_counter() - t0
    return {"beams_per_s": beams / t_fast, "numpy_beams_per_s": n_ref / t_ref,
            "max_diff_bits": float(np.abs(ref - fast[:n_ref]).max())}


def freiburg_realtime(duration_s: float = 3600.0, robots: int = 50) -> dict:
    """50 robots with lidar, information-driven headings and consensus on the Freiburg plan (Stage's
    bitmap, 90 m x 80 m; a generated 90 m x 80 m office without ../shared/data) at 0.1 m cells:
    simulated seconds per wall second, and the maps' memory in tiles against dense grids."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "studies"))
    from reproduce_ch7 import environment  # the chapter-7 study's environments (Stage's bitmaps)

    from swarmmap.explore import ExplorationConfig, explore

    d, source = environment("freiburg")
    cfg = OccupancyConfig(resolution_m=0.1)
    explore(d, exploration=ExplorationConfig(robots=2, duration_s=1.0, strategy="mi-levy"), occupancy=cfg, rng=0)
    t0 = time.perf_counter()
    r = explore(d, exploration=ExplorationConfig(robots=robots, duration_s=duration_s, strategy="mi-levy"),
                occupancy=cfg, rng=1)
    wall = time.perf_counter() - t0
    ny, nx = r.maps[0].grid.shape
    return {"source": source, "realtime": duration_s / wall, "wall_s": wall, "coverage": float(r.coverage_union[-1]),
            "tiles_mib": sum(m.memory_bytes() for m in r.maps) / 2**20, "dense_mib": robots * ny * nx * 9 / 2**20,
            "spread": float(1 - r.consensus_spread().min())}


def exchange_cost(seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    d = dm.from_shapes((90.0, 80.0))
    cfg = OccupancyConfig(resolution_m=0.1)
    a, b = OccupancyMap.over(d, cfg), OccupancyMap.over(d, cfg)
    for _ in range(400):  # both maps explore the same places, then agree
        pose = (rng.uniform(2, 88), rng.uniform(2, 78), 0.0)
        for m in (a, b):
            update(m, pose, np.linspace(-np.pi, np.pi, 72, endpoint=False), np.full(72, 2.0), range_max=2.0)
    exchange(a, b)
    for m in (a, b):
        update(m, (45.0, 40.0, 0.0), np.linspace(-np.pi, np.pi, 72, endpoint=False), np.full(72, 1.0), range_max=2.0)
    update(a, (10.0, 10.0, 0.0), np.linspace(-np.pi, np.pi, 72, endpoint=False), np.full(72, 1.0), range_max=2.0)
    t0 = time.perf_counter()
    touched = exchange(a, b)
    tracked = time.perf_counter() - t0
    La, Lb = a.dense()[0], b.dense()[0]
    t0 = time.perf_counter()
    avg = 0.5 * (La + Lb)
    _ = avg.copy(), (La > 0) | (Lb > 0)
    full = time.perf_counter() - t0
    return {"tiles": len(a.tiles), "touched": touched, "tracked_s": tracked, "full_s": full,
            "map_mib": a.memory_bytes() / 2**20}


def main(argv=None):
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--freiburg-seconds", type=float, default=3600.0, help="the Freiburg run's simulated time, s")
    args = ap.parse_args(argv)
    r = rays()
    print(f"ray casting: {r['rays_per_s']:.3g} rays/s jumping free squares ({r['cell_by_cell_rays_per_s']:.3g} cell by cell; goal >= 5e6), a NumPy ray march "
          f"{r['numpy_rays_per_s']:.3g} rays/s ({r['rays_per_s'] / r['numpy_rays_per_s']:.0f}x); against a 0.5 mm march "
          f"{r['differ']} of {r['checked']} ranges differ by more than 1 mm (rays that clip a cell's corner by less "
          f"than the march's step)")
    u = update_speed()
    print(f"map update: {u['scans_per_s']:.0f} scans/s of 72 beams (numba, one kernel per scan) against "
          f"{u['reference_scans_per_s']:.0f} scans/s for a per-beam Python loop "
          f"({u['scans_per_s'] / u['reference_scans_per_s']:.0f}x); observed cells "
          f"{'the same' if u['same_cells'] else 'DIFFERENT'}, -ln P within {u['max_diff']:.1e} (the logarithm's rounding)")
    e = exchange_cost()
    print(f"consensus exchange on 90 m x 80 m at 0.1 m: {e['touched']} of {e['tiles']} tiles differ; tracked "
          f"{e['tracked_s'] * 1e3:.2f} ms against {e['full_s'] * 1e3:.1f} ms averaging the full grids; "
          f"one map {e['map_mib']:.1f} MiB after 400 scans")
    i = information_speed()
    print(f"beam information: {i['beams_per_s']:.3g} beams/s of 40 cells (numba) against {i['numpy_beams_per_s']:.3g} "
          f"for NumPy ({i['beams_per_s'] / i['numpy_beams_per_s']:.0f}x); they agree within {i['max_diff_bits']:.1e} bits")
    f = freiburg_realtime(args.freiburg_seconds)
    print(f"50 robots on the {f['source']} Freiburg plan (90 m x 80 m, 0.1 m cells, mi-levy, lidar, consensus), "
          f"{args.freiburg_seconds:g} s: "
          f"{f['realtime']:.0f}x real time (goal >= 60x; Stage about 1x), {f['wall_s']:.0f} s; maps {f['tiles_mib']:.0f} MiB "
          f"in tiles against {f['dense_mib']:.0f} MiB as dense grids (goal: well under 1 GB); coverage {f['coverage']:.3f}, "
          f"map norms within {f['spread']:.1%}")


if __name__ == "__main__":
    main()
